"""The compile stage of the native build, run in its own process by ``native.py``:

    python -m fmu_src.packaging.native_compile REGISTRY OUT_DIR RAISED

REGISTRY names a module whose ``CFUNCS`` maps each entry's C name to (Python function, numba signature).
``native.py`` starts this with NUMBA_CPU_NAME=generic (numba then optimises for a baseline CPU and
caches under that name) and a numba cache of its own (ANCF_MODEL_CACHE_DIR), so that the host-CPU cache
of the library is never mixed with it. Writes into OUT_DIR:

    entries.o      one x86-64 PIC object: the entries, global; everything else internal
    entries.ll     its LLVM IR (for a reader)
    compile.json   the entries' C types, the symbols the object leaves undefined, the timings

The recipe: every entry is compiled as a ``numba.cfunc`` and its LLVM module taken (all callees linked
in). numba's own cfunc wrapper reports an exception through the Python C API under the GIL; instead each
entry is a thin wrapper in LLVM IR that calls numba's inner function (numba's calling convention:
``i32 status = inner(ret*, excinfo**, args...)``) and returns the inner function's return value, or
RAISED (the header's ANCF_NATIVE_RAISED) when numba's code raised. The modules are linked into one, every symbol but
the entries made internal, and global dead-code elimination drops numba's wrappers with their Python
references. The object is emitted for cpu "x86-64" with no extra features (SSE2: any x86-64).
"""
import importlib
import json
import os
import sys
import time

TRIPLE = "x86_64-unknown-linux-gnu"
CPU, FEATURES = "x86-64", ""
#: numba's status codes of a call that returned normally (RETCODE_OK, RETCODE_NONE)
NUMBA_RETURNED = (0, -2)
#: LLVM argument types an entry may take (C: pointers, int64/int32 and double/float scalars)
ARG_TYPES = ("ptr", "i64", "i32", "double", "float")
C_TYPES = {"float64": "double", "float32": "float", "int64": "int64_t", "int32": "int32_t",
           "uint64": "uint64_t", "uint32": "uint32_t"}

WRAPPER = """
define {ret} @{entry}({params}) {{
entry:
  %ret = alloca {ret}, align 8
  store {ret} 0, ptr %ret
  %exc = alloca ptr, align 8
  store ptr null, ptr %exc
  %st = call i32 @{inner}(ptr %ret, ptr %exc{args})
  {checks}
  br i1 %ok, label %good, label %bad
good:
  %r = load {ret}, ptr %ret
  ret {ret} %r
bad:
  ret {ret} {raised}
}}
declare i32 @{inner}(ptr, ptr{types})
"""


def c_type(numba_type) -> str:
    """The C type of a numba argument or return type of an entry ('double *', 'int64_t', ...)."""
    from numba import types
    if isinstance(numba_type, types.CPointer):
        return c_type(numba_type.dtype) + " *"
    name = str(numba_type)
    if name not in C_TYPES:
        raise TypeError(f"an entry takes pointers, integers and floats only, not {name}")
    return C_TYPES[name]


def wrapper_ir(entry, inner, ret, arg_types, raised):
    params = ", ".join(f"{t} %a{k}" for k, t in enumerate(arg_types))
    args = "".join(f", {t} %a{k}" for k, t in enumerate(arg_types))
    conds = [f"%ok{k} = icmp eq i32 %st, {code}" for k, code in enumerate(NUMBA_RETURNED)]
    conds.append("%ok = or i1 %ok0, %ok1")
    return WRAPPER.format(entry=entry, inner=inner, ret=ret, params=params, args=args,
                          checks="\n  ".join(conds), raised=raised,
                          types="".join(", " + t for t in arg_types))


def entry_module(llvm, name, cf, raised):
    """The cfunc's LLVM module with the entry ``name`` wrapping numba's inner function; numba's cfunc
    wrapper made internal (dead after the link)."""
    mod = llvm.parse_assembly(cf.inspect_llvm())
    outer = mod.get_function(cf.native_name)
    inner_name = cf.native_name[len("cfunc."):] if cf.native_name.startswith("cfunc.") else None
    try:
        inner = mod.get_function(inner_name) if inner_name else None
    except NameError:
        inner = None
    arg_types = [str(a.type) for a in outer.arguments]
    ret = str(outer.global_value_type.get_function_return())
    bad = [t for t in arg_types if t not in ARG_TYPES]
    if bad or ret not in ("i64", "i32"):
        raise TypeError(f"{name}: an entry returns an integer status and takes pointers and scalars; "
                        f"numba gave {ret} ({', '.join(arg_types)})")
    if inner is None:
        raise RuntimeError(f"{name}: numba's inner function {inner_name!r} is not in the module")
    inner_args = [str(a.type) for a in inner.arguments]
    if inner_args != ["ptr", "ptr"] + arg_types:
        raise TypeError(f"{name}: numba's inner function takes ({', '.join(inner_args)}), expected "
                        f"(ptr, ptr, {', '.join(arg_types)})")
    outer.linkage = "internal"
    wrapper = llvm.parse_assembly(wrapper_ir(name, inner_name, ret, arg_types, raised))
    wrapper.triple, wrapper.data_layout = mod.triple, mod.data_layout
    mod.link_in(wrapper)
    return mod


def host_specific_attributes(ir_text):
    """Function attributes that would override the target machine's CPU (none are expected with
    NUMBA_CPU_NAME=generic)."""
    return sorted({line.strip() for line in ir_text.splitlines()
                   if line.startswith("attributes") and ('"target-cpu"' in line or '"target-features"' in line)})


def build(registry_name, out_dir, raised):
    import numba
    import llvmlite.binding as llvm
    from numba.core import config

    if (config.CPU_NAME or "").lower() != "generic":
        raise RuntimeError(f"the native build needs NUMBA_CPU_NAME=generic, got {config.CPU_NAME!r}")
    registry = importlib.import_module(registry_name)
    entries = registry.CFUNCS
    t0 = time.perf_counter()
    compiled, signatures = {}, {}
    for name, (fn, sig) in entries.items():
        compiled[name] = numba.cfunc(sig, nopython=True)(fn)
        signatures[name] = [c_type(sig.return_type), [c_type(a) for a in sig.args]]
    t_compile = time.perf_counter() - t0

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    tm = llvm.Target.from_triple(TRIPLE).create_target_machine(cpu=CPU, features=FEATURES, opt=3, reloc="pic",
                                                               codemodel="default")
    combined = None
    for name, cf in compiled.items():
        mod = entry_module(llvm, name, cf, raised)
        if combined is None:
            combined = mod
        else:
            combined.link_in(mod)
    combined.triple, combined.data_layout = TRIPLE, str(tm.target_data)
    local = (llvm.Linkage.internal, llvm.Linkage.private)
    for value in list(combined.functions) + list(combined.global_variables):
        if not value.is_declaration and value.name not in entries and value.linkage not in local:
            value.linkage = "internal"
    pm = llvm.create_new_module_pass_manager()
    pm.add_global_dead_code_eliminate_pass()
    pm.add_strip_dead_prototype_pass()
    pm.run(combined, llvm.create_pass_builder(tm, llvm.create_pipeline_tuning_options(speed_level=2)))
    combined.verify()
    text = str(combined)
    overriding = host_specific_attributes(text)
    if overriding:
        raise RuntimeError("numba's IR names a CPU of its own, which would override the baseline: "
                           + "; ".join(overriding))
    with open(os.path.join(out_dir, "entries.ll"), "w") as fh:
        fh.write(text)
    with open(os.path.join(out_dir, "entries.o"), "wb") as fh:
        fh.write(tm.emit_object(combined))
    declared = sorted(f.name for f in combined.functions if f.is_declaration and not f.name.startswith("llvm."))
    external_data = sorted(g.name for g in combined.global_variables if g.is_declaration)
    info = dict(entries=signatures, declared=declared, external_data=external_data,
                defined=sum(1 for f in combined.functions if not f.is_declaration),
                compile_seconds=round(t_compile, 1), emit_seconds=round(time.perf_counter() - t0 - t_compile, 1),
                numba=numba.__version__, cpu_name=config.CPU_NAME, cpu=CPU, features=FEATURES, triple=TRIPLE)
    with open(os.path.join(out_dir, "compile.json"), "w") as fh:
        json.dump(info, fh, indent=1)


def main(argv):
    if len(argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    build(argv[1], argv[2], int(argv[3]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

"""The FMUs' two flavours side by side in one run: self-contained (the builder frozen inside the FMU) and
light (``--runtime host``: the host's python3 builds changed parameters). Writes docs/benchmarks/fmu.md.

    python benchmarks/fmu.py [--repeat 3] [--steps 1500] [--out docs/benchmarks/fmu.md]

For SliderCrank and SpinUp, each flavour, through a plain C host (tests/c_host/portable_host.c):
1. Size: the .fmu file, and the frozen builder unpacked.
2. Start with a changed parameter (the builder runs): time from fmi2Instantiate to the end of the first
   doStep, first start on empty caches (a fresh unzip, and the page cache of the FMU's files and of the
   builder's Python dropped with posix_fadvise), then a second start on the same unzip; and the start at
   the default parameters (the prebuilt plan, no builder).
3. Per doStep at a 1 ms communication step (set the input + fmi2DoStep), against a trivial C FMU (y = u,
   benchmarks/trivial_fmu.c) through the same host: the step is native in both flavours, so the
   difference to the trivial FMU is the model's own cost.
4. The in-process path: the library's Simulation of the FMU's default configuration (tests/fmu_support.
   lib_sim) in this process, one advance_to per 1 ms step with the same held input; the FMU's per-doStep
   cost minus this is what the FMU boundary adds.
5. The glibc floor (objdump -T: the newest GLIBC_ symbol version) of the binary and of the frozen builder.
6. Through fmpy in this process (``--fmpy``: only these): SliderCrank's set input + doStep + get output at 1 ms
   against the trivial FMU's, and SpinUp's 30 s run (``simulate_fmu``, its second and later runs: on the FMU
   extracted once, from the .fmu file, and the trivial FMU through the same call, fmpy's own cost) against
   exudyn's (benchmarks/peer.py's ``exudyn_cable``), each with its error; best of at least 5 runs.
Starts: medians of --repeat runs; per doStep: the best of them (the least disturbed by other processes);
flavours alternating.
"""
import argparse
import datetime
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

FLAVOURS = ("self-contained", "host")
#: a changed parameter per FMU (the builder runs), the held input, the outputs
CASES = {"SliderCrank": ({"E_rod": 6e7}, ("crank_torque", 0.01), ("crank_angle",)),
         "SpinUp": ({"E": 8e10}, None, ("hub_angle",))}


def cc():
    from fmu_src.packaging.binary import find_c_compiler
    found = find_c_compiler()
    if found is None:
        raise SystemExit("benchmarks/fmu.py needs a C compiler (cc, gcc or clang)")
    return found


def compile_tools(tmp: Path):
    host, trivial = tmp / "portable_host", tmp / "trivial.so"
    subprocess.run([cc(), "-O2", "-o", str(host), str(ROOT / "tests" / "c_host" / "portable_host.c"), "-ldl"],
                   check=True)
    subprocess.run([cc(), "-O2", "-shared", "-fPIC", "-o", str(trivial), str(ROOT / "benchmarks" / "trivial_fmu.c")],
                   check=True)
    return host, trivial


def evict(paths):
    """Drop the page cache of every file under ``paths`` (what a cold start on another machine reads)."""
    for base in paths:
        for dirpath, _, files in os.walk(base):
            for f in files:
                try:
                    fd = os.open(os.path.join(dirpath, f), os.O_RDONLY)
                except OSError:
                    continue
                try:
                    os.fdatasync(fd)            # a fresh unzip's pages are dirty: written back, then dropped
                    os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
                finally:
                    os.close(fd)


def host_args(path, unzip, name, params, stop, step):
    from fmpy import read_model_description
    _, held, outputs = CASES[name]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [str(unzip / "binaries" / "linux64" / f"{name}.so"), md.guid, (unzip / "resources").as_uri(), repr(stop),
            repr(step), str(vr[held[0]] if held else -1), repr(held[1] if held else 0.0)]
    args += [str(vr[o]) for o in outputs]
    for p, value in params.items():
        args += ["-p", f"{vr[p]}={value!r}"]
    return args


def run_host(host, args, env):
    proc = subprocess.run([str(host)] + args, capture_output=True, text=True, env=env, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"portable_host failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    out = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    return float(out["first_step"]), float(out.get("per_step", "nan"))


def environment():
    """The C host's environment: no Python variables; the light flavour's builder is this Python."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV", "LD_"))}
    env["ANCF_FMU_PYTHON"] = sys.executable
    return env


def python_dirs():
    import numpy
    return [Path(sys.base_prefix) / "lib", Path(numpy.__file__).resolve().parents[1]]


def machine() -> str:
    cpu = "unknown CPU"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{platform.node()}, {cpu}, {os.cpu_count()} cores, Linux {platform.release()}, load {os.getloadavg()}"


def commit() -> str:
    proc = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True)
    return proc.stdout.strip() or "unknown"


def library_step(name, steps: int, repeat: int) -> float:
    """Best time per 1 ms step of the library in this process (advance_to per step), the FMU's default
    configuration and held input (CASES), after a warm-up run (the kernels compiled or loaded)."""
    import time
    from fmu_support import lib_sim
    held = CASES[name][1]
    best = float("inf")
    for k in range(repeat + 1):
        sim = lib_sim(name)
        if held:
            sim.set_input(*held)
        t0 = time.perf_counter()
        for i in range(1, steps + 1):
            res = sim.advance_to(i * 1e-3)
            if not res.success:
                raise RuntimeError(f"library {name}: {res.message}")
        if k:                                        # the first run warms up
            best = min(best, (time.perf_counter() - t0) / steps)
    return best


def initialised(unzip, guid, identifier, name):
    """fmpy's FMU2Slave of the FMU extracted in ``unzip`` (its binary loaded into this process), instantiated
    and after fmi2ExitInitializationMode at t = 0 with the start values."""
    from fmpy.fmi2 import FMU2Slave
    fmu = FMU2Slave(guid=guid, unzipDirectory=str(unzip), modelIdentifier=identifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


def fmpy_per_step(unzip, guid, identifier, vr_in, vr_out, value, steps):
    """Time per 1 ms step of set input + fmi2DoStep + get output through fmpy's FMU2Slave (the FMU's
    binary loaded into this process), after fmi2ExitInitializationMode."""
    import time
    fmu = initialised(unzip, guid, identifier, "bench")
    t0 = time.perf_counter()
    for i in range(steps):
        fmu.setReal([vr_in], [value])
        fmu.doStep(currentCommunicationPoint=i * 1e-3, communicationStepSize=1e-3)
        fmu.getReal([vr_out])
    per_step = (time.perf_counter() - t0) / steps
    fmu.terminate()
    fmu.freeInstance()
    return per_step


#: the trivial FMU's modelDescription.xml, so that fmpy.simulate_fmu can run it (u: input, y = u: output)
TRIVIAL_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="trivial" guid="g" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="trivial" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/></Outputs></ModelStructure>
</fmiModelDescription>
"""

#: SpinUp's run through fmpy.simulate_fmu: the span, the output interval (= the communication step: every
#: doStep ends on an output time, the FMU sub-steps inside at its h_max) and the output whose error counts
SPIN_STOP, SPIN_INTERVAL, SPIN_OUTPUT = 30.0, 0.05, "tip_longitudinal_deflection"


def in_use(unzip, md, names) -> dict:
    """The calculated parameters ``names`` (``*_in_use``: the configuration model = auto chose) of the FMU
    extracted in ``unzip`` at its start values, read after fmi2ExitInitializationMode."""
    variables = {v.name: v for v in md.modelVariables}
    fmu = initialised(unzip, md.guid, md.coSimulation.modelIdentifier, "in_use")
    getters = {"Real": fmu.getReal, "Integer": fmu.getInteger, "String": fmu.getString}
    values = {n: getters[variables[n].type]([variables[n].valueReference])[0] for n in names if n in variables}
    fmu.terminate()
    fmu.freeInstance()
    return {n: v.decode() if isinstance(v, bytes) else v for n, v in values.items()}


def fmpy_rows(paths, trivial, tmp: Path, steps: int, repeat: int) -> list:
    """The rows through fmpy in this process (best of ``repeat`` interleaved runs):
    * SliderCrank's doStep at 1 ms against the trivial FMU's;
    * SpinUp's 30 s run through fmpy.simulate_fmu, output every SPIN_INTERVAL (its communication step), its
      second and later runs: (a) on the FMU extracted once, its model description read once (fmpy takes a
      directory and a model description; the counterpart of exudyn's model built outside its timing), (b) from
      the .fmu file (extraction, walk and clean-up of the unzipped FMU included), (c) the trivial FMU through
      the same call on the same grid: fmpy's own cost of the run; against exudyn's on the same output grid,
      each with its error against the peer benchmark's reference."""
    import time
    import numpy as np
    from fmpy import extract, read_model_description, simulate_fmu
    from ancf_studies.errors import relative_error
    from ancf_studies.peers import exudyn_cable
    from peer import cached_reference
    md = read_model_description(str(paths["SliderCrank"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(paths["SliderCrank"]), unzipdir=str(tmp / "fmpy_SliderCrank"))
    trivial_dir = tmp / "fmpy_trivial"
    (trivial_dir / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(trivial, trivial_dir / "binaries" / "linux64" / "trivial.so")
    (trivial_dir / "modelDescription.xml").write_text(TRIVIAL_MD)
    sc, tr = [], []
    for _ in range(repeat):
        sc.append(fmpy_per_step(unzip, md.guid, md.coSimulation.modelIdentifier, vr["crank_torque"],
                                vr["rod_midpoint_deflection"], 0.01, steps))
        tr.append(fmpy_per_step(trivial_dir, "g", "trivial", 0, 1, 0.01, steps))
    sc_use = in_use(unzip, md, ("model_in_use", "rod_elements_in_use", "h_max_in_use"))
    rows = [(f"SliderCrank doStep at 1 ms, set input + doStep + get output (model {sc_use.get('model_in_use')}, "
             f"{sc_use.get('rod_elements_in_use')} rod el, h_max {sc_use.get('h_max_in_use'):g})", min(sc),
             "trivial FMU", min(tr), "")]

    ref, _ = cached_reference("spin-up-simo", SPIN_STOP, SPIN_INTERVAL)
    spin_md = read_model_description(str(paths["SpinUp"]))
    spin_dir = extract(str(paths["SpinUp"]), unzipdir=str(tmp / "fmpy_SpinUp"))
    trivial_md = read_model_description(str(trivial_dir))
    kw = dict(stop_time=SPIN_STOP, output_interval=SPIN_INTERVAL)
    runs = {"dir": lambda: simulate_fmu(spin_dir, model_description=spin_md, output=[SPIN_OUTPUT], **kw),
            "file": lambda: simulate_fmu(str(paths["SpinUp"]), output=[SPIN_OUTPUT], **kw),
            "trivial": lambda: simulate_fmu(str(trivial_dir), model_description=trivial_md, output=["y"], **kw)}
    walls, errors = {k: [] for k in runs}, {}
    for k in range(repeat + 1):
        for key, run in runs.items():
            t0 = time.perf_counter()
            result = run()
            if k:                                    # the first run loads the binary
                walls[key].append(time.perf_counter() - t0)
            if key != "trivial":
                as_ours = np.zeros(len(result), dtype=[("t", "f8"), (SPIN_OUTPUT, "f8")])
                as_ours["t"], as_ours[SPIN_OUTPUT] = result["time"], result[SPIN_OUTPUT]
                errors[key] = relative_error(as_ours, ref, SPIN_OUTPUT)
    exudyn_cable.load_exudyn(fast=True)
    peers = []
    for elements, h, tol in ((3, 0.025, 1e-4), (3, 0.0125, 1e-4), (4, 0.025, 1e-4)):
        pw, e = [], None
        for _ in range(repeat):
            res, info = exudyn_cable.spin_up("simo", elements, h=h, t_end=SPIN_STOP, dt_out=SPIN_INTERVAL,
                                             rho_inf=0.9, newton_tolerance=tol)
            pw.append(info["wall_time"])
            e = relative_error(res, ref, SPIN_OUTPUT)
        peers.append((min(pw), e, f"exudyn {elements} el, h {h:g}, newton {tol:g}"))
    good = [p for p in peers if p[1] <= max(errors["dir"], 0.01)] or peers
    wall, e, label = min(good, key=lambda p: p[0])
    peer = f"{label} (error {100 * e:.2f} %)"
    su_use = in_use(spin_dir, spin_md, ("model_in_use", "elements_in_use", "modes_in_use", "h_max_in_use"))
    config = (f"model {su_use.get('model_in_use')}, {su_use.get('elements_in_use')} el "
              f"{su_use.get('modes_in_use')} modes, h_max {su_use.get('h_max_in_use'):g}")
    n_steps = int(round(SPIN_STOP / SPIN_INTERVAL))
    rows += [
        (f"SpinUp 30 s, fmpy.simulate_fmu on the extracted FMU, {n_steps} doSteps of {SPIN_INTERVAL:g} s "
         f"({config}; error {100 * errors['dir']:.2f} %)", min(walls["dir"]), peer, wall, ""),
        (f"the same from the .fmu file (unzip and clean-up included; error {100 * errors['file']:.2f} %)",
         min(walls["file"]), peer, wall, ""),
        (f"fmpy's own cost: the trivial FMU through the same call, {n_steps} doSteps", min(walls["trivial"]), peer,
         wall, ""),
    ]
    return rows


def render_fmpy(rows) -> list:
    lines = ["", "Through fmpy in this process (best of the runs, interleaved; the error of "
             "tip_longitudinal_deflection against benchmarks/peer.py's reference, over the output times). The "
             "SpinUp run records its output "
             f"every {SPIN_INTERVAL:g} s, the reference's grid, and that is its communication step: SpinUp's hub "
             "follows the paper's profile inside the FMU (drive = profile, the default: its inputs are unused), "
             "so a master needs a doStep per output time and no more; the FMU sub-steps at the h_max that "
             "model = auto chose. exudyn records on the same grid; its time is SolveSystem's (the model built "
             "and assembled outside it).",
             "", "| case | ours | against | its time | ratio |", "|---|---|---|---|---|"]
    for case, ours, other, theirs, _ in rows:
        unit, scale = ("us", 1e6) if theirs < 1e-3 else ("s", 1.0)
        lines.append(f"| {case} | {ours * scale:.3g} {unit} | {other} | {theirs * scale:.3g} {unit} | "
                     f"{ours / theirs:.2f} |")
    return lines


def main_fmpy(args):
    """Only the rows through fmpy (the light flavour's FMUs; no PyInstaller needed); prints them."""
    from fmu_src.packaging.build import build
    with tempfile.TemporaryDirectory(prefix="bench_fmpy_") as tmp:
        tmp = Path(tmp)
        _, trivial = compile_tools(tmp)
        paths = build(list(CASES), dest=tmp / "host", cross_check=False, verbose=False, runtime="host", ssp=False)
        rows = fmpy_rows(paths, trivial, tmp, args.steps, max(5, args.repeat))
    print(f"benchmarks/fmu.py --fmpy, commit {commit()}, {machine()}")
    print("\n".join(render_fmpy(rows)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure, the median is reported (default 3)")
    ap.add_argument("--steps", type=int, default=1500,
                    help="1 ms steps of the per-doStep runs (default 1500: SliderCrank's held torque spins the "
                         "crank up beyond what its step resolves after a few seconds)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks" / "fmu.md"), help="the generated page")
    ap.add_argument("--fmpy", action="store_true", help="only the rows through fmpy (prints; writes no page)")
    args = ap.parse_args(argv)
    if args.fmpy:
        return main_fmpy(args)

    from fmu_src.packaging import freeze
    from fmu_src.packaging.binary import glibc_floor
    from fmu_src.packaging.build import build
    if not freeze.have_pyinstaller():
        raise SystemExit(freeze.NO_PYINSTALLER)
    env = environment()
    rows, floors = {}, {}
    with tempfile.TemporaryDirectory(prefix="bench_fmu_") as tmp:
        tmp = Path(tmp)
        host, trivial = compile_tools(tmp)
        paths = {fl: build(list(CASES), dest=tmp / fl, cross_check=False, verbose=False, runtime=fl, ssp=False)
                 for fl in FLAVOURS}
        app = freeze.frozen_builder(verbose=False)
        floors["binary"] = None
        for name in CASES:
            for fl in FLAVOURS:
                rows[(name, fl)] = {"size": paths[fl][name].stat().st_size, "cold": [], "warm": [], "default": [],
                                    "step": []}
        for k in range(args.repeat):
            for name, (params, _, _) in CASES.items():
                for fl in FLAVOURS:
                    r, path = rows[(name, fl)], paths[fl][name]
                    unzip = tmp / f"unzip_{name}_{fl}_{k}"
                    with zipfile.ZipFile(path) as z:
                        z.extractall(unzip)
                    if floors["binary"] is None:
                        floors["binary"] = glibc_floor(unzip / "binaries" / "linux64" / f"{name}.so")
                    evict([unzip] + (python_dirs() if fl == "host" else []))
                    r["cold"].append(run_host(host, host_args(path, unzip, name, params, 0.002, 1e-3), env)[0])
                    r["warm"].append(run_host(host, host_args(path, unzip, name, params, 0.002, 1e-3), env)[0])
                    r["default"].append(run_host(host, host_args(path, unzip, name, {}, 0.002, 1e-3), env)[0])
                    r["step"].append(run_host(host, host_args(path, unzip, name, {}, args.steps * 1e-3, 1e-3),
                                              env)[1])
                    shutil.rmtree(unzip)
        trivial_step = min(
            run_host(host, [str(trivial), "g", (tmp).as_uri(), repr(args.steps * 1e-3), "1e-3", "0", "1.0", "1"],
                     env)[1] for _ in range(args.repeat))
        library = {name: library_step(name, args.steps, args.repeat) for name in CASES}
        fmpy = fmpy_rows(paths["host"], trivial, tmp, args.steps, max(5, args.repeat))
        floors["builder"] = freeze.app_floor(app)
        app_bytes = freeze.app_size(app)
    page = render(rows, floors, app_bytes, trivial_step, library, args) + "\n".join(render_fmpy(fmpy)) + "\n"
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page)
    print(page)


def render(rows, floors, app_bytes, trivial_step, library, args) -> str:
    med = statistics.median
    lines = [
        "# FMU flavours: size, start, per-doStep cost (generated)",
        "",
        f"Generated by `python benchmarks/fmu.py --repeat {args.repeat} --steps {args.steps}` on "
        f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, commit `{commit()}`.",
        f"Machine: {machine()}.",
        "",
        "Start = from fmi2Instantiate to the end of the first doStep in a plain C host (tests/c_host/"
        "portable_host.c), median of the runs. *Cold*: a fresh unzip with the page cache of the FMU's files (and, "
        "for the light flavour, of its Python's) dropped; *warm*: the same unzip again; *default*: the start "
        "values (the prebuilt plan, no builder). Per doStep: set the input + fmi2DoStep at a 1 ms step, at the "
        "default parameters, the best of the runs; both flavours step with the same native code, so a difference "
        "between them is the machine's noise. *Library*: the same configuration and input in this process "
        "(Simulation.advance_to per 1 ms step, best of the runs): the in-process path without the FMU.",
        "",
        "| FMU | flavour | .fmu size | start, changed parameter, cold | warm | start, default parameters "
        "| per doStep | per doStep, trivial FMU | per step, library in-process |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (name, fl), r in rows.items():
        lines.append(f"| {name} | {fl} | {r['size'] / 1e6:.1f} MB | {med(r['cold']):.2f} s | {med(r['warm']):.2f} s "
                     f"| {med(r['default']) * 1e3:.1f} ms | {min(r['step']) * 1e6:.2f} us | "
                     f"{trivial_step * 1e6:.3f} us | {library[name] * 1e6:.2f} us |")
    b = floors["builder"]
    lines += [
        "",
        f"Frozen builder unpacked: {app_bytes / 1e6:.1f} MB.",
        "",
        "glibc floor (objdump -T, the newest GLIBC_ symbol version): the FMU binary "
        f"{floors['binary']}; the frozen builder {b['glibc']} (and libstdc++ with GLIBCXX_{b['glibcxx']}).",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()

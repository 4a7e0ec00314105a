"""The library's layering: ``ancf_model`` never imports the studies, the build script, the charting library,
the peer or the scale-out (statically: every import statement of every module, at module level or inside a
function, relative or absolute, and every importlib.import_module of a literal name), its modules import
each other without a cycle, and importing the library and running a mechanism loads none of them."""
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "ancf_model"
#: top-level names the library must never import
FORBIDDEN = ("ancf_studies", "build_fmu", "matplotlib", "exudyn", "dask", "distributed", "pytest")


def modules():
    """{dotted module name: path} of every module of the library."""
    out = {}
    for path in sorted(LIBRARY.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imported_names(name, path):
    """The absolute names module ``name`` imports: (line, imported name) for every import statement anywhere
    in it (a name from ``from m import x`` is m.x, which is a module or an attribute of m)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            out += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in \
                ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
            out.append((node.lineno, str(node.args[0].value)))
    return out


def internal_edges(mods):
    """{module: {library modules it imports}}: an imported name maps to the longest module name it starts with."""
    edges = {}
    for name, path in mods.items():
        for _, imported in imported_names(name, path):
            if not imported.startswith("ancf_model"):
                continue
            target = imported
            while target not in mods and "." in target:
                target = target.rpartition(".")[0]
            if target != name:
                edges.setdefault(name, set()).add(target)
    return edges


def cycles(edges):
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_analysis_sees_relative_function_level_and_dynamic_imports(tmp_path):
    """The checker itself, on a module that hides its imports."""
    path = tmp_path / "hidden.py"
    path.write_text("import importlib\nfrom . import sibling\n\ndef f():\n    from ..other import thing\n"
                    "    import matplotlib.pyplot as plt\n    return importlib.import_module('exudyn')\n")
    names = {n for _, n in imported_names("ancf_model.sub.hidden", path)}
    assert {"ancf_model.sub.sibling", "ancf_model.other.thing", "matplotlib.pyplot", "exudyn"} <= names
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_library_never_imports_the_studies_the_build_script_or_the_extras():
    mods = modules()
    assert "ancf_model.system" in mods and "ancf_model.integrators.generalized_alpha.step" in mods
    bad = [f"{path.relative_to(ROOT)}:{line}: {imported}" for name, path in mods.items()
           for line, imported in imported_names(name, path) if imported.split(".")[0] in FORBIDDEN]
    assert not bad, "\n".join(bad)


def test_the_library_modules_import_each_other_without_a_cycle():
    edges = internal_edges(modules())
    assert edges["ancf_model.system"] and edges["ancf_model.control"]     # the analysis found the imports
    assert cycles(edges) == []


def test_importing_the_library_and_running_a_mechanism_loads_no_study_module(tmp_path):
    code = ("import json, sys\n"
            "import ancf_model\n"
            "from ancf_model.mechanisms import slider_crank\n"
            "from ancf_model.simulation import Simulation\n"
            "from ancf_model.selection import fmu_selection\n"
            "sim = Simulation(slider_crank('B'), h_max=1e-3)\n"
            "assert sim.advance_to(0.005).success\n"
            "fmu_selection('slider-crank', 0.03)\n"
            "print(json.dumps(sorted(sys.modules)))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=str(tmp_path),
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    assert "ancf_model.system" in loaded
    assert not [m for m in loaded if m.split(".")[0] in FORBIDDEN]

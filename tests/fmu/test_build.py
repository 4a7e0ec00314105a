"""The build (fmu_src/packaging, build_fmu.py): what an FMU holds, its module names, the command line, the
renaming of the bundled imports, and the fallback to pythonfmu's binary without a C compiler.

The FMUs are built once per session into a temporary directory by the packaging's functions (our binary),
with cross-check references for short horizons (the full-horizon files are what ``python build_fmu.py``
writes into dist/)."""
import subprocess
import sys
import zipfile

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402

from fmu_support import FMPY_WORKER, ROOT, SC_OUT, SU_OUT  # noqa: E402
from fmu_src.packaging import binary  # noqa: E402
from fmu_src.packaging.binary import prepare_binary, pythonfmu_binary  # noqa: E402
from fmu_src.packaging.build import build  # noqa: E402
from fmu_src.packaging.sources import rename_imports, source_hash  # noqa: E402


def test_validate_and_bundle(fmus):
    dest, paths = fmus
    from fmpy.validation import validate_fmu
    for name, path in paths.items():
        assert validate_fmu(str(path)) == [], name
        proc = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)], capture_output=True, text=True)
        assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr
        md = read_model_description(str(path), validate=True)
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
        assert float(md.defaultExperiment.stopTime) == {"SliderCrank": 1.6, "SpinUp": 30.0}[name]
        assert float(md.defaultExperiment.startTime) == 0.0
        for v in md.modelVariables:
            assert v.description, v.name
            if v.type == "Real":
                assert v.unit, v.name
            else:
                assert v.variability in ("fixed", "discrete"), v.name
            if v.causality == "parameter":
                assert v.variability == "fixed" and v.initial == "exact", v.name
        with zipfile.ZipFile(path) as z:
            files = z.namelist()
            cfg = z.read("resources/fmu_python.cfg").decode()
        entries = dict(line.split("=", 1) for line in cfg.splitlines() if "=" in line and not line.startswith("#"))
        lib = next(line.split("=", 1)[1] for line in cfg.splitlines() if line.startswith("package=ancf_model_"))
        assert f"binaries/linux64/{name}.so" in files
        assert entries["version"] == f"{sys.version_info[0]}.{sys.version_info[1]}"
        assert entries["guid"] == md.guid
        assert f"resources/{lib}/__init__.py" in files
        assert f"resources/{entries['module'].replace('.', '/')}.py" in files       # the module the binary imports
        assert f"resources/{entries['slave_module']}.py" in files
        # the library modules the FMU never imports are not bundled, nor an un-renamed copy
        for unused in ("studies.py", "figures.py", "__main__.py"):
            assert f"resources/{lib}/{unused}" not in files
        assert not any(f.startswith(("resources/ancf_model/", "resources/pythonfmu/")) for f in files)
        assert not any(f.startswith("binaries/win64") for f in files)
    names = {v.name for v in read_model_description(str(paths["SliderCrank"])).modelVariables}
    assert {"crank_torque", *SC_OUT, "model", "formulation", "method", "rho_inf", "h_max", "tol"} <= names
    names = {v.name for v in read_model_description(str(paths["SpinUp"])).modelVariables}
    assert {"hub_speed_command", "hub_torque", *SU_OUT, "case", "drive", "omega_s", "T_s", "hub_inertia"} <= names


def test_module_names_are_content_hashes(fmus, tmp_path):
    """Same source: the same bundled module names; a different source (another start value): a different
    slave module, the same library."""
    _, paths = fmus

    def names(path):
        with zipfile.ZipFile(path) as z:
            cfg = z.read("resources/fmu_python.cfg").decode()
        return {k: v for k, v in (line.split("=", 1) for line in cfg.splitlines() if "=" in line and not
                                  line.startswith("#")) if k in ("module", "slave_module")} | \
            {"packages": sorted(line.split("=", 1)[1] for line in cfg.splitlines() if line.startswith("package="))}

    again = build(["SliderCrank"], dest=tmp_path / "same", cross_check=False, verbose=False, binary="ours")
    other = build(["SliderCrank"], dest=tmp_path / "other", overrides={"SliderCrank": {"E_rod": 1e8}},
                            cross_check=False, verbose=False, binary="ours")
    a, b, c = names(paths["SliderCrank"]), names(again["SliderCrank"]), names(other["SliderCrank"])
    assert a == b
    assert c["slave_module"] != a["slave_module"] and c["packages"] == a["packages"] and c["module"] == a["module"]
    with zipfile.ZipFile(other["SliderCrank"]) as z:
        md = z.read("modelDescription.xml").decode()
    assert 'name="E_rod"' in md and 'start="100000000"' in md


def test_build_help():
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    for opt in ("--fmu", "--dest", "--set", "--no-cross-check", "--binary"):
        assert opt in proc.stdout


def test_rename_imports():
    m = {"ancf_model": "ancf_model_x"}
    src = "from ancf_model.a import b\nimport ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    out = rename_imports(src, m)
    assert out == "from ancf_model_x.a import b\nimport ancf_model_x as ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    with pytest.raises(ValueError):
        rename_imports("import ancf_model.a\n", m)


def test_rename_imports_of_the_runtime_subpackage():
    """A dotted key renames the subpackage and what is under it, leaves its siblings alone (the describe step
    then refuses them), and refuses ``import`` of it (that would bind the top-level name)."""
    m = {"fmu_src.runtime": "ancf_fmu_runtime_x", "pythonfmu": "pythonfmu_y"}
    src = ("from fmu_src.runtime import AncfSlaveBase\nfrom fmu_src.runtime.variables import Var\n"
           "from fmu_src.packaging import build\nfrom pythonfmu import Fmi2Slave\n")
    assert rename_imports(src, m) == ("from ancf_fmu_runtime_x import AncfSlaveBase\n"
                                      "from ancf_fmu_runtime_x.variables import Var\n"
                                      "from fmu_src.packaging import build\nfrom pythonfmu_y import Fmi2Slave\n")
    for refused in ("import fmu_src.runtime\n", "import fmu_src.runtime.slave\n"):
        with pytest.raises(ValueError):
            rename_imports(refused, m)


def test_source_hash():
    a = source_hash({"x.py": b"1", "y.py": b"2"})
    assert len(a) == 10 and a == source_hash({"y.py": b"2", "x.py": b"1"})
    assert a != source_hash({"x.py": b"1", "y.py": b"3"})
    assert a != source_hash({"x.py": b"1", "z.py": b"2"})        # the path counts too


def test_fallback_to_pythonfmu_binary_without_a_compiler(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(binary, "find_c_compiler", lambda: None)
    with pytest.warns(RuntimeWarning, match="NO C COMPILER FOUND"):
        paths = build(["SliderCrank"], dest=tmp_path, cross_check=False, verbose=False)
    assert "NO C COMPILER FOUND" in capsys.readouterr().err
    with zipfile.ZipFile(paths["SliderCrank"]) as z:
        assert z.read("binaries/linux64/SliderCrank.so") == pythonfmu_binary().read_bytes()
    md = read_model_description(str(paths["SliderCrank"]), validate=True)
    assert not md.coSimulation.canInterpolateInputs          # pythonfmu's binary cannot
    # it still runs (in its own process: pythonfmu 0.7's binary may crash at exit)
    proc = subprocess.run([sys.executable, "-c", FMPY_WORKER, str(paths["SliderCrank"]),
                           extract(str(paths["SliderCrank"]), unzipdir=str(tmp_path / "u"))],
                          capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith("ok"), proc.stderr[-2000:]
    with pytest.raises(RuntimeError, match="no C compiler"):
        prepare_binary("ours")

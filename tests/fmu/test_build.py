"""The build (fmu_src/packaging, build_fmu.py): what an FMU holds, its module names, the command line, the
renaming of the bundled imports, and a clear stop without a C compiler.

The FMUs are built once per session into a temporary directory by the packaging's functions, with
cross-check references for short horizons (the full-horizon files are what ``python build_fmu.py`` writes
into dist/)."""
import html
import subprocess
import sys
import zipfile

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402

from fmu_support import ROOT, SC_OUT  # noqa: E402
from fmu_src.packaging import binary  # noqa: E402
from fmu_src.packaging.binary import glibc_floor  # noqa: E402
from fmu_src.packaging.build import build  # noqa: E402
from fmu_src.packaging.sources import rename_imports, source_hash  # noqa: E402
from fmu_src.runtime.builder import REQUIREMENTS  # noqa: E402
from fmu_src.runtime.plan_format import decode  # noqa: E402


def _names(path):
    """The bundled module names (the BUILDER record of resources/model.bin: runtime, slave module, class)."""
    from fmu_src.runtime.records import Reader, read_container
    with zipfile.ZipFile(path) as z:
        _, records = read_container(z.read("resources/model.bin"), b"ANCFMODL")
        files = z.namelist()
    r = Reader(next(p for t, p in records if t == 4))
    runtime, slave, cls = r.string(), r.string(), r.string()
    packages = sorted({f.split("/")[1] for f in files if f.startswith("resources/") and f.count("/") > 1
                       and "__pycache__" not in f.split("/")[1]})
    return {"module": runtime, "slave_module": slave, "class": cls, "packages": packages}


def test_validate_and_bundle(fmus):
    dest, paths = fmus
    from fmpy.validation import validate_fmu
    for name, path in list(paths.items()) + [("SpeedController", dest / "SpeedController.fmu")]:
        assert validate_fmu(str(path)) == [], name
        proc = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)], capture_output=True, text=True)
        assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr
        md = read_model_description(str(path), validate=True)
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
        assert {c.name for c in md.logCategories} >= {"logEvents", "logStatusWarning", "logStatusDiscard",
                                                  "logStatusError", "logStatusFatal", "logAll"}
        for v in md.modelVariables:
            assert v.description, v.name
            if v.type == "Real":
                assert v.unit, v.name
            if v.causality == "parameter":
                assert v.variability == "fixed" and v.initial == "exact", v.name
            if v.causality == "calculatedParameter":
                assert v.variability == "fixed" and v.initial == "calculated" and v.start is None, v.name
        with zipfile.ZipFile(path) as z:
            files = z.namelist()
            plan = decode(z.read("resources/plan.bin"))
            page = z.read("documentation/index.html").decode()
        assert f"binaries/linux64/{name}.so" in files
        assert {"resources/model.bin", "resources/plan.bin", "documentation/index.html"} <= set(files)
        assert plan.error is None and plan.env_error is None and len(plan.F) > 0
        names = _names(path)
        assert f"resources/{names['module'].replace('.', '/')}.py" in files
        assert f"resources/{names['slave_module']}.py" in files
        for unused in ("studies.py", "figures.py", "__main__.py", "cli.py"):
            assert not any(f.endswith(f"/{unused}") and "ancf_model_" in f for f in files)
        assert not any(f.startswith(("resources/ancf_model/", "resources/pythonfmu/")) for f in files)
        assert not any(f.startswith("binaries/win64") for f in files)
        # the page names every variable, the glibc floor and what a parameter change needs
        for v in md.modelVariables:
            assert f"<code>{v.name}</code>" in page
        assert f"glibc {glibc_floor_of(path)} or newer" in page and "MIT" in page
        if any(f.startswith("resources/builder/") for f in files):     # self-contained: its builder's needs
            assert "no Python installation" in page and html.escape(REQUIREMENTS) not in page
        else:
            assert html.escape(REQUIREMENTS) in page
    names = {v.name for v in read_model_description(str(paths["SliderCrank"])).modelVariables}
    assert {"crank_torque", *SC_OUT, "model", "formulation", "rho_inf", "h_max", "model_in_use"} <= names
    assert not {"method", "tol"} & names                      # generalized-alpha only (docs/fmu.md)


def glibc_floor_of(path):
    import tempfile
    with zipfile.ZipFile(path) as z, tempfile.TemporaryDirectory() as tmp:
        so = z.extract(next(f for f in z.namelist() if f.endswith(".so")), tmp)
        return glibc_floor(so)


def test_module_names_are_content_hashes(fmus, tmp_path):
    """Same source: the same bundled module names and GUID; a different start value: a different slave module
    and GUID, the same library, and a prebuilt plan for the new start value."""
    _, paths = fmus
    again = build(["SliderCrank"], dest=tmp_path / "same", cross_check=False, verbose=False)
    other = build(["SliderCrank"], dest=tmp_path / "other", overrides={"SliderCrank": {"E_rod": 1e8}},
                  cross_check=False, verbose=False)
    a, b, c = _names(paths["SliderCrank"]), _names(again["SliderCrank"]), _names(other["SliderCrank"])
    assert a == b
    assert c["slave_module"] != a["slave_module"] and c["module"] == a["module"]
    assert [p for p in c["packages"] if p.startswith("ancf_model_")] == \
        [p for p in a["packages"] if p.startswith("ancf_model_")]
    guids = [read_model_description(str(p)).guid for p in (paths["SliderCrank"], again["SliderCrank"],
                                                             other["SliderCrank"])]
    assert guids[0] == guids[1] != guids[2]
    with zipfile.ZipFile(other["SliderCrank"]) as z:
        md = z.read("modelDescription.xml").decode()
        plans = [decode(z.read("resources/plan.bin"))]
    with zipfile.ZipFile(paths["SliderCrank"]) as z:
        plans.append(decode(z.read("resources/plan.bin")))
    assert 'name="E_rod"' in md and 'start="100000000.0"' in md
    assert plans[0].digest != plans[1].digest and list(plans[0].F) != list(plans[1].F)


@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp", "SpeedController"])
def test_the_prebuilt_plan_is_the_library_plan_bit_for_bit(fmus, name):
    """resources/plan.bin, made by the FMU's builder on its bundled sources with numba's JIT off (no kernel
    compiled or run), holds the buffers the library's plan API gives in this process, byte for byte."""
    import numpy as np
    from ancf_model.integrators import make_integrator
    from ancf_model.native.plan import build_controller_plan, mechanism_plan
    from fmu_src.packaging.slaves import fmu_parameters, slave_class
    dest, _ = fmus
    with zipfile.ZipFile(dest / f"{name}.fmu") as z:
        plan = decode(z.read("resources/plan.bin"))
    cls = slave_class(name)
    if cls.FAMILY == "controller":
        ref = build_controller_plan(cls.make_system(**fmu_parameters(name)[0]), t0=0.0)
    else:
        mech, integ = fmu_parameters(name)
        system = cls.make_system(**mech)
        cls.add_error_estimate(system, cls.start_values(), mech, integ)       # the FMU's estimate output
        ref = mechanism_plan(system, make_integrator(system, "generalized_alpha", **integ), 0.0)
    assert plan.family == ref.family
    for key in ("F", "I", "S0", "SI0"):
        got, want = np.asarray(getattr(plan, key)), getattr(ref, key)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), key


def test_build_help():
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    for opt in ("--fmu", "--dest", "--set", "--no-cross-check", "--runtime", "--native-object"):
        assert opt in proc.stdout


def test_a_bad_set_names_the_parameter(tmp_path):
    with pytest.raises(ValueError, match="unknown parameter/input in --set: \\['E_rood'\\]"):
        build(["SliderCrank"], dest=tmp_path, overrides={"SliderCrank": {"E_rood": 1.0}}, cross_check=False,
              verbose=False)
    with pytest.raises(ValueError, match="E_rod = -1.0 is invalid"):
        build(["SliderCrank"], dest=tmp_path, overrides={"SliderCrank": {"E_rod": -1.0}}, cross_check=False,
              verbose=False)


def test_rename_imports():
    m = {"ancf_model": "ancf_model_x"}
    src = "from ancf_model.a import b\nimport ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    out = rename_imports(src, m)
    assert out == "from ancf_model_x.a import b\nimport ancf_model_x as ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    with pytest.raises(ValueError):
        rename_imports("import ancf_model.a\n", m)


def test_rename_imports_of_the_runtime_subpackage():
    """A dotted key renames the subpackage and what is under it, leaves its siblings alone, and refuses
    ``import`` of it (that would bind the top-level name)."""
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


def test_no_c_compiler_stops_the_build_with_a_clear_message(tmp_path, monkeypatch):
    """No pythonfmu binary fallback any more: without a C compiler the build stops and says what to install
    (build_fmu exits with status 1 and the message on stderr)."""
    def none(*args):
        raise binary.NativeBuildError("no toolchain")
    monkeypatch.setattr(binary, "find_c_compiler", lambda: None)
    monkeypatch.setattr(binary.native_toolchain, "find_toolchain", none)
    with pytest.raises(RuntimeError, match="no C compiler found") as exc:
        build(["SliderCrank"], dest=tmp_path, cross_check=False, verbose=False, native=tmp_path / "x.o")
    assert "Install one" in str(exc.value)
    assert not (tmp_path / "SliderCrank.fmu").exists()
    import build_fmu
    monkeypatch.setattr(build_fmu, "build", lambda *a, **k: (_ for _ in ()).throw(RuntimeError(binary.NO_COMPILER)))
    assert build_fmu.main(["--fmu", "SliderCrank"]) == 1

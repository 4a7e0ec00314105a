"""Our FMUs in the study: built from the current source, driven through fmpy's ``FMU2Slave``.

The study drives an FMU as a co-simulation master does: at every communication point t_c it sets the
input, and, for ``input_mode = "interpolated"``, its first derivative (``fmi2SetRealInputDerivatives``,
order 1), then calls ``fmi2DoStep(t_c, H)``; it reads the outputs at every point of the study's output
grid (every communication point when the step is longer). The input is the mechanism's own law sampled
at t_c:
  * SliderCrank: the crank torque M(t) = 0.01 (1 - exp(-t/0.167)) N m for t <= 0.7 s, 0 after; held: M(t_c)
    over the step; interpolated: M(t_c) with the slope (M(t_c + H) - M(t_c)) / H (the line through the
    samples, as a master that interpolates a sampled signal gives it);
  * SpinUp (``drive = speed``): the Eq. 56 hub speed w(t) = ws/Ts (t - Ts/(2 pi) sin(2 pi t/Ts)) for
    t < Ts, ws after, as ``hub_speed_command``, held or with the slope of the line to the next sample;
  * ``input_mode = "none"`` (SpinUp only): no input, the FMU's built-in Eq. 56 profile (drive = profile).
The errors are against the same reference as the library runs: the continuous law.

fmpy 0.3.32's ``simulate_fmu(set_input_derivatives=True)`` cannot drive these FMUs (it assumes 9 inputs),
hence the explicit stepping.

``built_fmus()`` builds SliderCrank.fmu and SpinUp.fmu by running the repository's build script
(``ancf_studies.fmus``: ``python build_fmu.py --dest DIR --fmu NAME --no-cross-check``) into the cache
directory, keyed by the hash of the library, the FMU sources and the build script; without the build script
or a C compiler the FMU rows say so in their reason. The FMU of a mechanism, its outputs and the input law
come from the mechanism's record (``record.fmu``, ``record.loads``).
"""
import hashlib
import tempfile
import time
from dataclasses import replace

from ancf_model import drives
from ancf_model.compiled.jit import SOURCE_HASH, cache_root
from ancf_model.drives import SpinUpSpeed
from ancf_model.mechanisms import RECORDS, SPIN_UP_CASES
from ancf_model.results import structured
from ..fmus import REPO, FmuUnavailable, build_fmus, c_compiler, require_repository
from .configs import default_crank, paper_mesh
#: the FMUs of the study, by name (the mechanisms whose record has one)
FMU_NAMES = tuple(dict.fromkeys(r.fmu.name for r in RECORDS.values() if r.fmu is not None))


def _build_hash():
    digest = hashlib.sha256(SOURCE_HASH.encode())
    sources = [p for p in (REPO / "fmu_src").rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    for path in sorted(sources) + [REPO / "build_fmu.py"]:
        digest.update(str(path.relative_to(REPO)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def built_fmus(log=None):
    """{name: path} of the study's FMUs (``FMU_NAMES``) built from the current source (cached)."""
    require_repository()
    dest = cache_root() / "fmus" / _build_hash()
    paths = {name: dest / f"{name}.fmu" for name in FMU_NAMES}
    if all(p.is_file() for p in paths.values()):
        return paths
    if c_compiler() is None:
        raise FmuUnavailable("no C compiler (cc, gcc, clang): our FMI binary cannot be built")
    if log is not None:
        log(f"building the FMUs into {dest} (once per source version) ...")
    start = time.time()
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=dest.parent, prefix=dest.name + ".part") as tmp:
        built = build_fmus(tmp, tuple(paths))
        dest.mkdir(parents=True, exist_ok=True)
        for name, path in paths.items():
            built[name].replace(path)
    if log is not None:
        log(f"  built in {time.time() - start:.0f} s")
    return paths


_UNZIPPED = {}


def _unzipped(path):
    from fmpy import extract
    key = str(path)
    if key not in _UNZIPPED:
        _UNZIPPED[key] = extract(key)
    return _UNZIPPED[key]


class _Instance:
    """One FMU instance (fmpy FMU2Slave), initialised with ``params``."""

    def __init__(self, path, params):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=_unzipped(path),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="study")
        self.fmu.instantiate(loggingOn=False)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in params.items():
            kind = types[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "String": self.fmu.setString}[kind]
            setter([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def free(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


def fmu_setup(cfg):
    """(FMU name, start values, input name or None, input law or None) of a configuration."""
    fmu = RECORDS[cfg.mechanism].fmu
    name = fmu.name
    params = {"model": cfg.model, "h_max": cfg.h_max}
    # a mesh parameter is derived from the model unless set: set it only where it differs from the model's
    if (cfg.elements, cfg.modes) != paper_mesh(cfg.mechanism, cfg.model):
        params["rod_elements" if name == "SliderCrank" else "elements"] = int(cfg.elements)
        params["rod_modes" if name == "SliderCrank" else "modes"] = int(cfg.modes)
    if fmu.input is not None:                   # the FMU's input, driven by the mechanism's law
        if cfg.crank_elements != default_crank(cfg.mechanism, cfg.model):
            params["crank_elements"] = int(cfg.crank_elements)
        if cfg.input_mode == "none":
            raise ValueError(f"{name} has no built-in law for {fmu.input}: input_mode must be held or interpolated")
        law = next(law for law in RECORDS[cfg.mechanism].loads if law.target == fmu.input)
        return name, params, fmu.input, getattr(drives, law.law)(**law.kwargs)
    case = cfg.mechanism.split("-")[-1]
    params["case"] = case
    if cfg.input_mode == "none":
        params["drive"] = "profile"
        return name, params, None, None
    params["drive"] = "speed"
    data = SPIN_UP_CASES[case]
    return name, params, "hub_speed_command", SpinUpSpeed(data["omega_s"], data["T_s"])


def run_fmu(cfg, path, clock=time.thread_time):
    """Drive the FMU at ``path`` through the configuration's span. Returns (result, record): the outputs on
    the study's output grid (or the communication points, if coarser) and the CPU time of the stepping
    loop (set input, doStep, get outputs), measured by ``clock`` in this thread."""
    name, params, input_name, law = fmu_setup(cfg)
    outputs = RECORDS[cfg.mechanism].fmu.outputs
    inst = _Instance(path, params)
    try:
        vr_out = [inst.vr[o] for o in outputs]
        H = cfg.fmu_step
        n = int(round(cfg.t_end / H))
        if abs(n * H - cfg.t_end) > 1e-9 * cfg.t_end:
            raise ValueError(f"fmu_step {H} must divide t_end {cfg.t_end}")
        every = max(1, int(round(cfg.dt_out / H)))
        rows = [[0.0] + list(inst.fmu.getReal(vr_out))]
        status, reason = "ok", ""
        start = clock()
        vr_in = [inst.vr[input_name]] if input_name else None
        for k in range(n):
            t = k * H
            if vr_in is not None:
                u = law(t)
                inst.fmu.setReal(vr_in, [u])
                if cfg.input_mode == "interpolated":
                    inst.fmu.setRealInputDerivatives(vr_in, [1], [(law(t + H) - u) / H])
            try:
                inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            except Exception as exc:  # noqa: BLE001 - fmpy raises on fmi2Discard/fmi2Error
                status, reason = "failed", f"fmi2DoStep at t={t:.6g}: {exc}"
                break
            if (k + 1) % every == 0 or k + 1 == n:
                rows.append([(k + 1) * H] + list(inst.fmu.getReal(vr_out)))
        cpu = clock() - start
    finally:
        inst.free()
    result = structured(("t",) + outputs, rows)
    return result, dict(status=status, reason=reason, cpu_time=cpu, steps=n)


def warm(path, cfg):
    """An untimed instance stepped a little (the first instance in a process imports the bundle)."""
    run_fmu(replace(cfg, t_end=2 * cfg.fmu_step, dt_out=cfg.fmu_step), path)

"""documentation/index.html of an FMU (FMI 2.0, section 2.1): what the model is, its variables with units and
ranges (from the declarations), how to choose the communication step, what the host needs, the licence."""
from __future__ import annotations

import html
from typing import Dict

from fmu_src.runtime.builder import REQUIREMENTS

from .model_description import package_version

#: per FMU: what it models, and how to choose the communication step (the repository's pages by name)
STEP_ADVICE: Dict[str, str] = {
    "SliderCrank": (
        "The master holds the crank torque over each communication step (or interpolates it linearly after "
        "fmi2SetRealInputDerivatives); the shorter the step, the closer the held torque follows its law. The "
        "DefaultExperiment step (1.6 ms, what fmpy uses by default) meets the stated 3 % with the paper's torque "
        "law; the measured errors per configuration and step are in docs/model-selection.md and "
        "docs/selection/slider-crank.csv, and where the coupling of a speed loop becomes unstable in "
        "docs/cosimulation.md (\"Where the coupling breaks: the stability map\")."),
    "SpinUp": (
        "With the built-in Eq. 56 profile there is no input: any communication step gives the same outputs at "
        "its points (the FMU sub-steps with h_max). With a speed or torque input the input is held over each "
        "step: choose it as for any sampled input. Measured errors per configuration: docs/model-selection.md, "
        "docs/selection/spin-up-simo.csv and spin-up-wu.csv."),
    "SpeedController": (
        "The command is sampled at each communication point and held over the step: the step is the "
        "controller's sampling period. docs/cosimulation.md gives the stable range of the speed loop with "
        "SliderCrank (\"Where the coupling breaks: the stability map\")."),
}


def _range(v) -> str:
    if v.choices:
        return ", ".join(v.choices)
    if v.kind in ("calculated", "output") or v.type is str:
        return ""
    return v.range_text().replace("a finite number", "").replace("an integer", "").strip()


def _start(v) -> str:
    return "" if v.kind in ("calculated", "output") else html.escape(repr(v.start) if v.type is str else f"{v.start:g}")


def _rows(cls) -> str:
    kinds = {"parameter": "parameter", "calculated": "calculated parameter", "input": "input", "output": "output"}
    rows = []
    for v in cls.declared():
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in (
            f"<code>{v.name}</code>", kinds[v.kind], {float: "Real", int: "Integer", str: "String"}[v.type],
            _start(v), html.escape(v.unit if v.type is float else ""), html.escape(_range(v)),
            html.escape(v.description))) + "</tr>")
    return "\n".join(rows)


def _builder_items(bundled) -> str:
    """The host requirements of building other parameter values: the bundled builder's (``bundled``: its
    floor, freeze.app_floor) or the light flavour's python3."""
    if bundled:
        return f"""<li>Other parameter values (or another start time) are built at the end of initialization by the FMU's
own builder, a separate process frozen with its Python and numpy (resources/builder/): no Python installation
is needed. It needs glibc {html.escape(bundled["glibc"])} or newer, and the system's libgcc_s.so.1 and libstdc++.so.6
(GLIBCXX_{html.escape(bundled["glibcxx"])} or newer), which every desktop or server Linux has. It is stopped after
<code>ANCF_FMU_BUILDER_TIMEOUT</code> seconds (default 120), never runs in the host's own interpreter, dies with the
host and leaves no file behind.</li>"""
    return f"""<li>Other parameter values (or another start time) are built at the end of initialization by a separate Python
process: {html.escape(REQUIREMENTS)}. The FMU uses the python executable named by <code>ANCF_FMU_PYTHON</code>, else
the first <code>python3</code> on PATH, and stops it after <code>ANCF_FMU_BUILDER_TIMEOUT</code> seconds (default
120). It never runs in the host's own interpreter and leaves no file behind.</li>"""


def documentation(cls, glibc: str, bundled=None) -> bytes:
    """The page for slave class ``cls``; ``glibc``: the floor of the FMU's binary; ``bundled``: the floor of
    its frozen builder (freeze.app_floor) in a self-contained FMU, None in the light flavour."""
    ex = cls.default_experiment
    name = cls.__name__
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}} td,th{{border:1px solid #ccc;padding:2px 6px;
vertical-align:top}} table{{border-collapse:collapse}}</style></head><body>
<h1>{name} (FMI 2.0 co-simulation)</h1>
<p>{html.escape(cls.fmu_description())}</p>
<p>{html.escape(cls.__doc__ or "")} Built by cms-ancf-fmu {package_version()} (a library of planar ANCF beams with
component-mode-synthesis modes after Iwai &amp; Kobayashi, DETC2003/VIB-48353). DefaultExperiment: {ex.start_time:g}
to {ex.stop_time:g} s, step {ex.step_size:g} s.</p>

<h2>Variables</h2>
<p>Parameters are fixed: set them before the end of initialization. A parameter whose start value means "chosen"
(auto, -1, 0: see its description) is chosen by the model; its calculated parameter <code>&lt;name&gt;_in_use</code>
tells the value in use from the end of initialization (or from a read in initialization mode). Outputs are
computed at the end of each step; no output depends directly on an input.</p>
<table><tr><th>name</th><th>causality</th><th>type</th><th>start</th><th>unit</th><th>range</th><th>description</th></tr>
{_rows(cls)}
</table>

<h2>Accuracy and the communication step</h2>
<p>With <code>model = auto</code> the FMU runs the cheapest measured configuration whose error stays within
<code>accuracy</code> (default 3 %: the error of the main output, max over the run relative to its peak, against
the converged response to the input as the FMU receives it, held over each communication step; the error of
holding the input is the master's choice of step, tabulated in docs/selection/family.md). Each doStep integrates with the generalized-alpha method in internal steps of at most
<code>h_max_in_use</code> and lands exactly on the communication point, so the communication step is free.
{html.escape(STEP_ADVICE.get(name, ""))}</p>
<p>A step the integrator cannot complete (its step halving fails at its floor) is fmi2Discard: the state is the last
good one, fmi2GetRealStatus(fmi2LastSuccessfulTime) says where, and fmi2GetBooleanStatus(fmi2Terminated) is true.
Restore an earlier FMU state to retry with a shorter step.</p>

<h2>Host requirements</h2>
<ul>
<li>Linux x86-64, glibc {html.escape(glibc)} or newer (the newest glibc symbol version the binary uses).</li>
<li>With every parameter at its start value (and the start time {ex.start_time:g} s) the FMU runs without Python: the
model for these values is prebuilt in resources/plan.bin.</li>
{_builder_items(bundled)}
<li>FMU states can be serialized (a versioned, code-free binary format); fmi2Reset, several instances, and instances in
parallel threads are supported.</li>
</ul>

<h2>Licence</h2>
<p>{html.escape(cls.license)}. {html.escape(cls.copyright)}.</p>
</body></html>
"""
    return page.encode("utf-8")

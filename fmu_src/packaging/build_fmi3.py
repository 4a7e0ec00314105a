"""The FMI 3.0 co-simulation FMUs (dist/fmi3/<Name>.fmu) of the mechanisms, from the same slaves, sources,
core and native entries as the FMI 2.0 ones (build.py); only the layer (fmu_src/c/fmi3.c over core3.c), the
modelDescription.xml (model_description_fmi3.py) and the instantiationToken differ.

    binaries/x86_64-linux/<Name>.so  the C core with its FMI 3.0 layer and the native model (exports fmi3*)
    resources/                   as for FMI 2.0: model.bin (its GUID is the instantiationToken), plan.bin,
                                 the renamed sources of the builder
    documentation/index.html     the FMI 2.0 page, edited for FMI 3.0 (documentation_fmi3)
"""
from __future__ import annotations

import html
import tempfile
import uuid
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

from .binary import compile_binary, glibc_floor, native_object
from .build import _GUID_NAMESPACE, build_one
from .documentation import documentation
from .sources import LIBRARY_DIR

#: the FMUs with an FMI 3.0 build, and where they go (below the FMI 2.0 ones' directory)
FMI3_FMUS = ("SliderCrank", "SpinUp")
SUBDIR = "fmi3"
PLATFORM = "x86_64-linux"  # FMI 3.0's platform tuple (2.5.1.1); FMI 2.0 says linux64

_DOC = """<h2>FMI 3.0</h2>
<p>This FMU is the FMI 3.0 co-simulation build of the model: the same model, the same C core and native
entries as the FMI 2.0 build, through an FMI 3.0 layer. Differences for a master:</p>
<ul>
<li>Tolerance, start and stop time come with fmi3EnterInitializationMode (there is no fmi3SetupExperiment);
there are no input derivatives: inputs are held over each communication step.</li>
<li>Every fmi3Error, a wrong call included, moves the instance to Terminated (FMI 3.0, 2.3.1): outputs and
FMU states can still be read; fmi3Reset starts again.</li>
<li>The structural parameter n_points (the size of the shape array) can be set only in Configuration Mode
(fmi3EnterConfigurationMode from Instantiated); another value than its start needs the Python builder, as
any parameter other than the start values.</li>
<li>The independent variable is <code>time</code>; FMU states serialize in the core's code-free format.</li>
</ul>
"""
_FAILED_STEP = ("<p>A step the integrator cannot complete (its step halving fails at its floor) is fmi3Error with "
                "terminateSimulation = true and lastSuccessfulTime = the time of the last good state, which the FMU "
                "keeps (its outputs and FMU state can be read in Terminated); the reason is logged whatever "
                "loggingOn says. Restore an earlier FMU state to retry with a shorter step.</p>")
_KIND = {"structural": ("structural parameter", "UInt64"), "output": ("output", "Float64 array")}


def _fmi3_rows(cls) -> str:
    rows = []
    for v in cls.FMI3_VARIABLES:
        kind, type_ = _KIND[v.kind]
        size = f"{v.min:g}..{v.max:g}" if v.kind == "structural" else f"[{v.dimension}]"
        start = f"{v.start:g}" if v.kind == "structural" else ""
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in (
            f"<code>{v.name}</code>", kind, type_, start, html.escape(v.unit), size, html.escape(v.description)))
            + "</tr>")
    rows.append("<tr><td><code>time</code></td><td>independent</td><td>Float64</td><td></td><td>s</td><td></td>"
                "<td>Simulation time</td></tr>")
    return "\n".join(rows)


def documentation_fmi3(cls, glibc: str, bundled=None) -> bytes:
    """The FMI 2.0 page (documentation.py) for the FMI 3.0 build: its title, the FMI 3.0-only variables, the
    answer to a failed step, and a section on what differs. RuntimeError if the page changed shape."""
    page = documentation(cls, glibc, bundled).decode("utf-8")
    edits = (("(FMI 2.0 co-simulation)", "(FMI 3.0 co-simulation)"),
             ("</table>", _fmi3_rows(cls) + "\n</table>"),
             ("<h2>Licence</h2>", _DOC + "\n<h2>Licence</h2>"))
    for old, new in edits:
        if old not in page:
            raise RuntimeError(f"documentation_fmi3: the FMI 2.0 page has no {old!r} any more")
        page = page.replace(old, new, 1)
    start = page.find("<p>A step the integrator cannot complete")
    end = page.find("</p>", start)
    if start < 0 or end < 0:
        raise RuntimeError("documentation_fmi3: the FMI 2.0 page has no paragraph on a failed step any more")
    return (page[:start] + _FAILED_STEP + page[end + 4:]).encode("utf-8")


def prepare_binary_fmi3(workdir: Path, native: Optional[Path] = None,
                        use_zig: Optional[bool] = None) -> Tuple[Path, str]:
    """(path of the FMI 3.0 binary, its glibc floor), as build.prepare_binary for FMI 2.0."""
    workdir = Path(workdir)
    obj = Path(native) if native is not None else native_object(workdir)
    so = compile_binary(workdir / "fmi3_cs.so", obj, use_zig, fmi3=True)
    return so, glibc_floor(so)


def instantiation_token(guid: str) -> str:
    """The FMI 3.0 build's token: derived from the FMI 2.0 GUID of the same sources, and different from it
    (resources of the two builds are never mixed up)."""
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, "fmi3" + guid)) + "}"


def build_fmi3(names: Sequence[str], dest: Path, library_dir: Path = LIBRARY_DIR,
               overrides: Optional[Dict[str, Dict[str, object]]] = None, native: Optional[Path] = None,
               use_zig: Optional[bool] = None, say=lambda *a: None,
               builder_app: Optional[Path] = None) -> Dict[str, Path]:
    """The FMI 3.0 FMUs of those of ``names`` that have one, into ``dest``/fmi3/ (self-contained with
    ``builder_app``, as build.build_one). {name: .fmu path}."""
    names = [n for n in names if n in FMI3_FMUS]
    out: Dict[str, Path] = {}
    if not names:
        return out
    overrides = overrides or {}
    with tempfile.TemporaryDirectory(prefix="fmi3_cs_") as work:
        binary = prepare_binary_fmi3(Path(work), native, use_zig)
        for name in names:
            out[name] = build_one(name, Path(dest) / SUBDIR, binary, library_dir, overrides.get(name),
                                  builder_app, fmi3=True)
            say(f"built {out[name]}")
    return out

"""The FMUs of cms-ancf-fmu: one slave module per FMU over one runtime, and the build that packs them.

    c/            the FMU's binary: a version-agnostic C core that owns the FMU (values, phases, logging, FMU
                  states, the plan, the builder process, the native step) and the FMI 2.0 layer; c/native/
                  the native entries' header (the object comes from packaging/native.py)
    runtime/      the Python side (bundled, renamed per source hash; run only by the builder process):
                  variable declarations, the slave base class, parameters -> plan
    packaging/    the build (staging, compiling and linking, model table, prebuilt plan, modelDescription.xml,
                  documentation, cross-check files, SSP, zipping);
                  ``build_fmu.py`` at the top of the repository is its command line
    *_fmu.py      one slave per FMU: its variables and its data (cross-check inputs, SSP systems), no physics

Import it from the repository's root (``import fmu_src.packaging``); the library never imports it.
"""

#: model name (= slave class = model identifier) -> its slave module in this folder, in build order
SLAVES = {
    "SliderCrank": "slidercrank_fmu",
    "SpinUp": "spinup_fmu",
    "SpeedController": "speedcontroller_fmu",
}

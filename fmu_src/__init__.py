"""The FMUs of cms-ancf-fmu: one slave module per FMU over one runtime, and the build that packs them.

    runtime/      what runs inside every FMU (bundled, renamed per source hash): variables, the slave base
                  class, the binding the C binary calls, the bootstrap, the FMU-state format
    c/            the FMI binary: a model-agnostic core, the Python link, the FMI 2.0 layer
    packaging/    the build (staging, compiling, modelDescription.xml, cross-check files, SSP, zipping);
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

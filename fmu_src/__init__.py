"""The FMUs of cms-ancf-fmu: one slave module per FMU over one runtime.

    runtime/      what runs inside every FMU (bundled, renamed per source hash): variables, the slave base
                  class, the binding the C binary calls, the bootstrap, the FMU-state format
    c/            the FMI binary: a model-agnostic core, the Python link, the FMI 2.0 layer
    *_fmu.py      one slave per FMU: its variables, no physics

``build_fmu.py`` at the top of the repository builds them. The library never imports this package.
"""

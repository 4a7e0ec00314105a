"""Peers: other solvers run on the same mechanisms, parameters and outputs as the library, for the
work-precision studies and the benchmarks.

``exudyn_cable``: exudyn's ``ObjectANCFCable2D`` (the conventional cubic ANCF cable in C++) with its
implicit generalised-alpha solver. exudyn is an optional extra (``pip install -e ".[peers]"``); this
package imports without it, and ``exudyn_available()`` says whether it is installed.

It is part of the studies (``ancf_studies``): the library never imports it, so neither do the FMUs.
"""
from .exudyn_cable import (PEER_OUTPUTS, ExudynUnavailable, cantilever, cantilever_static, exudyn_available,
                           load_exudyn, slider_crank, spin_up)

__all__ = ["PEER_OUTPUTS", "ExudynUnavailable", "exudyn_available", "load_exudyn", "slider_crank", "spin_up",
           "cantilever", "cantilever_static"]

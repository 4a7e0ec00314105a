"""The paper's example mechanisms, one function each, returning a ready ``System``.

``MECHANISMS`` maps the command-line names to a ``Mechanism``: calling it builds the system with the
paper's defaults (``MECHANISMS["slider-crank"](model="B")``); it also carries the default time span,
step size and output interval, the paper's CMS model for that example and the name of the output the
paper plots.
"""
from dataclasses import dataclass, field
from functools import partial

from .cantilever import CANTILEVER_MODELS, beam_gradient, beam_shape, cantilever
from .four_bar import FOUR_BAR_MODELS, closure, four_bar, grashof_crank_rocker
from .models import MODEL_FORMULATION, MODELS
from .slider_crank import SLIDER_CRANK_MODELS, rigid_slider_crank, slider_crank
from .spin_up import SPIN_UP_CASES, SPIN_UP_MODELS, spin_up


@dataclass(frozen=True)
class Mechanism:
    """A named example: ``build(model=..., **parameters)`` and its defaults."""
    name: str
    build: object
    models: dict                     # model letter -> {body: (n_elements, n_modes)}
    t_end: float                     # default time span [s] (the paper's figure)
    h_max: float                     # default generalized-alpha step [s]
    dt_out: float                    # default output interval [s]
    paper_models: tuple              # the CMS models the paper shows for this example
    reference_model: str             # the conventional model of the paper's comparison
    plot: tuple                      # outputs the paper plots
    flexible_body: str               # body that --elements / --modes refer to
    mesh_keywords: tuple = ("elements", "modes")
    description: str = ""
    extra: dict = field(default_factory=dict)

    def __call__(self, model=None, **kwargs):
        return self.build(model=model or self.paper_models[0], **kwargs)

    def mesh_overrides(self, elements=None, modes=None):
        """Keyword arguments setting the flexible body's element and mode counts."""
        out = {}
        if elements is not None:
            out[self.mesh_keywords[0]] = int(elements)
        if modes is not None:
            out[self.mesh_keywords[1]] = int(modes)
        return out


MECHANISMS = {
    "spin-up-simo": Mechanism("spin-up-simo", partial(spin_up, "simo"), SPIN_UP_MODELS["simo"], 30.0, 5e-3, 0.05,
                              ("B",), "D", ("tip_longitudinal_deflection", "tip_transverse_deflection"), "beam",
                              description="Spin-up, Simo & Vu-Quoc 1986 (Fig. 5)"),
    "spin-up-wu": Mechanism("spin-up-wu", partial(spin_up, "wu"), SPIN_UP_MODELS["wu"], 30.0, 5e-3, 0.05,
                            ("B",), "D", ("tip_transverse_deflection", "tip_longitudinal_deflection"), "beam",
                            description="Spin-up, Wu & Haug 1988 (Fig. 4)"),
    "cantilever": Mechanism("cantilever", cantilever, CANTILEVER_MODELS, 14.0, 1e-2, 0.05, ("A", "B", "C"), "E",
                            ("tip_deflection", "tip_axial_displacement"), "beam",
                            description="Flexible cantilever under an Eq. 57 tip force (Fig. 6, 7)"),
    "slider-crank": Mechanism("slider-crank", slider_crank, SLIDER_CRANK_MODELS, 1.6, 1e-3, 0.005,
                              ("A", "B", "C"), "E", ("rod_midpoint_deflection", "crank_angle"), "rod",
                              ("rod_elements", "rod_modes"),
                              description="Flexible slider-crank, Escalona, Hussien & Shabana 1998 (Fig. 8, 10)"),
    "four-bar": Mechanism("four-bar", four_bar, FOUR_BAR_MODELS, 1.6, 1e-3, 0.005, ("A",), "E",
                          ("coupler_midpoint_deflection", "crank_angle"), "coupler",
                          ("coupler_elements", "coupler_modes"),
                          description="Flexible four-bar, assumed Grashof crank-rocker (Fig. 9, 11)"),
}

__all__ = ["MODELS", "MODEL_FORMULATION", "MECHANISMS", "Mechanism", "slider_crank", "rigid_slider_crank",
           "SLIDER_CRANK_MODELS", "spin_up", "SPIN_UP_CASES", "SPIN_UP_MODELS", "cantilever", "CANTILEVER_MODELS",
           "beam_shape", "beam_gradient", "four_bar", "FOUR_BAR_MODELS", "closure", "grashof_crank_rocker"]

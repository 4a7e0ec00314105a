"""The paper's example mechanisms, one function each, returning a ready ``System``.

Each mechanism module holds its builder and its record (``record.MechanismRecord``: the run defaults, load
laws, reference, selection, FMU, study and figure settings). ``MECHANISMS`` maps the command-line names to a
``Mechanism`` (record + builder): calling it builds the system with the paper's defaults
(``MECHANISMS["slider-crank"](model="B")``); ``RECORDS`` maps them to the records.
"""
from functools import partial

from .cantilever import CANTILEVER_MODELS, beam_gradient, beam_shape, cantilever
from .cantilever import RECORD as CANTILEVER
from .four_bar import FOUR_BAR_MODELS, closure, four_bar, grashof_crank_rocker
from .four_bar import RECORD as FOUR_BAR
from .models import MODEL_FORMULATION, MODELS
from .record import MechanismRecord
from .slider_crank import SLIDER_CRANK_MODELS, rigid_slider_crank, slider_crank
from .slider_crank import RECORD as SLIDER_CRANK
from .spin_up import RECORDS as SPIN_UP_RECORDS
from .spin_up import SPIN_UP_CASES, SPIN_UP_MODELS, spin_up


class Mechanism:
    """A named example: ``record`` (its facts, ``mechanisms.record``) and ``build(model=..., **parameters)``.
    Calling it builds the system with the paper's model unless another is given; the run defaults of the
    record are attributes (``t_end``, ``h_max``, ``dt_out``, ``paper_models``, ...)."""

    def __init__(self, record, build):
        self.record, self.build = record, build

    name = property(lambda self: self.record.name)
    description = property(lambda self: self.record.description)
    models = property(lambda self: self.record.models)
    t_end = property(lambda self: self.record.run.t_end)
    h_max = property(lambda self: self.record.run.h_max)
    dt_out = property(lambda self: self.record.run.dt_out)
    paper_models = property(lambda self: self.record.run.paper_models)
    reference_model = property(lambda self: self.record.run.reference_model)
    plot = property(lambda self: self.record.run.plot)
    flexible_body = property(lambda self: self.record.run.flexible_body)
    mesh_keywords = property(lambda self: self.record.run.mesh_keywords)

    def __call__(self, model=None, **kwargs):
        return self.build(model=model or self.paper_models[0], **kwargs)

    def __repr__(self):
        return f"Mechanism({self.name!r})"

    def mesh_overrides(self, elements=None, modes=None):
        """Keyword arguments setting the flexible body's element and mode counts."""
        out = {}
        if elements is not None:
            out[self.mesh_keywords[0]] = int(elements)
        if modes is not None:
            out[self.mesh_keywords[1]] = int(modes)
        return out


#: the command-line name -> Mechanism, one per record
MECHANISMS = {m.name: m for m in (*(Mechanism(r, partial(spin_up, r.name.split("-")[-1])) for r in SPIN_UP_RECORDS),
                                  Mechanism(CANTILEVER, cantilever), Mechanism(SLIDER_CRANK, slider_crank),
                                  Mechanism(FOUR_BAR, four_bar))}
#: the records, by name
RECORDS = {name: m.record for name, m in MECHANISMS.items()}


def mechanism(name):
    """``MECHANISMS[name]``, or a ValueError naming the valid mechanisms."""
    if name not in MECHANISMS:
        raise ValueError(f"mechanism must be one of {sorted(MECHANISMS)}, got {name!r}")
    return MECHANISMS[name]


def fmu_record(fmu_name):
    """The record of the mechanism an FMU simulates at its start values (SpinUp: the simo case)."""
    for record in RECORDS.values():
        if record.fmu is not None and record.fmu.name == fmu_name and not record.fmu.start_values:
            return record
    raise ValueError(f"no mechanism record for the FMU {fmu_name!r}")


__all__ = ["MODELS", "MODEL_FORMULATION", "MECHANISMS", "RECORDS", "Mechanism", "MechanismRecord", "mechanism",
           "fmu_record", "slider_crank", "rigid_slider_crank",
           "SLIDER_CRANK_MODELS", "spin_up", "SPIN_UP_CASES", "SPIN_UP_MODELS", "cantilever", "CANTILEVER_MODELS",
           "beam_shape", "beam_gradient", "four_bar", "FOUR_BAR_MODELS", "closure", "grashof_crank_rocker"]

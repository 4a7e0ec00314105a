"""What a slave declares for the build besides its variables: its FMI Cross-Check files and the SSP systems
it closes. Plain data; the build (fmu_src/packaging) reads it, the FMU at run time does not.

``record_experiment`` and ``record_cross_check`` read both from the mechanism's record (``record.fmu`` and
``record.loads``, ancf_model/mechanisms), so that a slave repeats none of the record's numbers.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Optional, Sequence, Tuple


@dataclass(frozen=True)
class CrossCheck:
    """The FMI Cross-Check files of an FMU (<Name>_in.csv, _ref.csv, _ref.opt).

    inputs:           t -> {FMU input name: value}: the input law written into <Name>_in.csv (one column per
                      key, in this order) and given to the reference run (by the inputs' library names)
    events:           times at which the law jumps: the input file holds two rows there, the value just before
                      and the value just after (a master that interpolates the table then sees the jump)
    stop_time:        the files' horizon; None: the DefaultExperiment's stop time
    output_interval:  the files' interval; None: the DefaultExperiment's step size
    refine:           the reference's configuration: the library run directly with the internal step
                      h_max / refine, and the inputs sampled every min(output_interval, h_max / refine)
    """

    inputs: Callable[[float], Dict[str, float]]
    events: Tuple[float, ...] = ()
    stop_time: Optional[float] = None
    output_interval: Optional[float] = None
    refine: int = 4


@dataclass(frozen=True)
class SspSystem:
    """An SSP 1.0 system structure (dist/<name>.ssp) of FMUs built together.

    components:   FMU model names, in the order of the SSD's elements
    connections:  (source FMU, its output, target FMU, its input)
    stop_time:    the SSD's DefaultExperiment stop time
    """

    name: str
    description: str
    components: Tuple[str, ...]
    connections: Tuple[Tuple[str, str, str, str], ...]
    stop_time: float


def record_experiment(record):
    """pythonfmu's DefaultExperiment from the record's FMU defaults (start 0, its stop time and step)."""
    from pythonfmu import DefaultExperiment
    return DefaultExperiment(start_time=0.0, stop_time=record.fmu.stop_time, step_size=record.fmu.step)


def record_law(record, target: str):
    """The ``ancf_model.drives`` law of ``record.loads`` that drives ``target``, built with its parameters."""
    from ancf_model import drives
    law = next((x for x in record.loads if x.target == target), None)
    if law is None:
        raise ValueError(f"{record.name}: no load law for {target!r} in its record (has "
                         f"{[x.target for x in record.loads]})")
    return getattr(drives, law.law)(**law.kwargs), law.jumps


def record_cross_check(record, unused_inputs: Sequence[str] = ()) -> CrossCheck:
    """The cross-check of the record's FMU: its input (``record.fmu.input``) driven by the record's law of it,
    with the law's jumps as events; or, without an input (the FMU's built-in drive), ``unused_inputs`` at 0."""
    name = record.fmu.input
    if name is None:
        zeros = {n: 0.0 for n in unused_inputs}
        return CrossCheck(inputs=lambda t: dict(zeros))
    law, jumps = record_law(record, name)
    return CrossCheck(inputs=lambda t: {name: law(t)}, events=tuple(jumps))

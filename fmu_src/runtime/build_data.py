"""What a slave declares for the build besides its variables: its FMI Cross-Check files and the SSP systems
it closes. Plain data; the build (fmu_src/packaging) reads it, the FMU at run time does not."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple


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

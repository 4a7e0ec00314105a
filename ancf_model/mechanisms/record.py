"""The facts of one mechanism in one frozen record, next to its builder, read by every consumer.

A ``MechanismRecord`` is plain data (numbers, names, tuples). Each mechanism module defines its record
(``spin_up.py`` two, one per case); ``mechanisms.MECHANISMS`` is built from them. The parts:

    run         what a run defaults to: span, step, output interval, the paper's models, the plotted outputs
    loads       the time laws that drive it (a ``drives`` function, its parameters, where it jumps)
    reference   the converged reference of the studies: every body's elements, step, the checked outputs
    selection   model selection: the converged outputs, the reference of the measured rows, their grid
                and load cases
    fmu         the FMU of the mechanism: its name and start values, DefaultExperiment, accuracy, the
                conditions its model = "auto" must meet, the cross-check input, its outputs
    sweep       the axes of the work-precision study
    figures     the paper's figure of the mechanism and the settings of its runs

The code that uses a part lives with its consumer (the library for ``run``, ``loads``, ``fmu``; the studies
package for the rest).
"""
from dataclasses import dataclass, field
from typing import Optional, Tuple


@dataclass(frozen=True)
class RunDefaults:
    t_end: float                     # default time span [s] (the paper's figure)
    h_max: float                     # default generalized-alpha step [s]
    dt_out: float                    # default output interval [s]
    paper_models: Tuple[str, ...]    # the CMS models the paper shows for this example
    reference_model: str             # the conventional model of the paper's comparison
    plot: Tuple[str, ...]            # outputs the paper plots
    flexible_body: str               # body that --elements / --modes refer to
    mesh_keywords: Tuple[str, str] = ("elements", "modes")


@dataclass(frozen=True)
class LoadLaw:
    """A time law of ``ancf_model.drives`` (``law``: the function's name) with its parameters; ``jumps``: the
    times at which its value jumps."""
    target: str
    law: str
    parameters: Tuple[Tuple[str, float], ...]
    jumps: Tuple[float, ...] = ()

    @property
    def kwargs(self):
        return dict(self.parameters)


@dataclass(frozen=True)
class ReferenceSettings:
    """A converged run of the mechanism's reference model: elements of every body, step, rho_inf;
    ``checked_outputs``: the outputs whose convergence the studies report; ``steady_from``: the start of
    the steady part [s] (the spin-up's steady extension)."""
    bodies: Tuple[Tuple[str, int], ...]
    h_max: float
    rho_inf: float = 0.9
    checked_outputs: Tuple[str, ...] = ()
    steady_from: Optional[float] = None


@dataclass(frozen=True)
class SelectionGrid:
    """The measured rows of model selection: flexible-body elements and modes, generalised-alpha steps, the
    output interval of the runs and of their reference, the FMU conditions (step, input mode)."""
    elements: Tuple[int, ...]
    modes: Tuple[int, ...]
    steps: Tuple[float, ...]
    dt_out: float
    ref_dt_out: float
    conditions: Tuple[Tuple[float, str], ...] = ()


@dataclass(frozen=True)
class SelectionSettings:
    """``outputs``: the outputs whose references converge (the ones a selection is made on);
    ``reference``: the reference of the measured rows; ``grid`` and ``cases`` (label, mechanism keyword
    arguments; "" is the nominal case): what is measured."""
    outputs: Tuple[str, ...]
    reference: ReferenceSettings
    grid: Optional[SelectionGrid] = None
    cases: Tuple[Tuple[str, Tuple[Tuple[str, float], ...]], ...] = ()


@dataclass(frozen=True)
class FmuDefaults:
    """The mechanism's FMU: its model name and the start values that select this mechanism, its
    DefaultExperiment (stop time, step, tolerance), the default ``accuracy`` of model = "auto" and the
    conditions (communication step, input mode) it must meet, the cross-check input (an input name whose
    law is in the record's ``loads``; None: the FMU's built-in drive) and the FMU's outputs."""
    name: str
    stop_time: float
    step: float
    outputs: Tuple[str, ...]
    start_values: Tuple[Tuple[str, object], ...] = ()
    tolerance: float = 1e-6
    accuracy: float = 0.03
    conditions: Tuple[Tuple[float, str], ...] = ()
    input: Optional[str] = None
    accuracy_outputs: Tuple[str, ...] = ()


@dataclass(frozen=True)
class StudySweep:
    """The axes of the work-precision study (see ``ancf_studies.work_precision.configs``)."""
    cms_meshes: tuple                # (elements, modes) for Models A, B, C
    conventional: tuple              # elements for Models D, E (no modes)
    steps: tuple                     # generalised-alpha steps of the mesh sweep
    rho_steps: tuple                 # steps of the rho_inf / Newton-tolerance sweep (paper meshes)
    quick_span: Tuple[float, float]  # (t_end, dt_out) of the quick sweep
    crank_variants: tuple = ()       # extra crank element counts for D and E (slider-crank, four-bar)
    scipy_tols: tuple = (1e-4, 1e-6)
    fmu_models: tuple = ()           # FMU rows: our models, communication steps
    fmu_steps: tuple = ()
    peer_meshes: tuple = ()          # exudyn element counts: (crank, flexible) for the slider-crank, n otherwise
    peer_steps: tuple = ()
    peer_newton: tuple = (1e-8, 1e-4)


@dataclass(frozen=True)
class HistoryFigure:
    """The paper's time-history figure: ``name`` (fig4, ...), the output, the models shown, the title;
    ``analytic`` (value, label): a line drawn across it."""
    name: str
    output: str
    models: Tuple[str, ...]
    title: str
    analytic: Optional[Tuple[float, str]] = None


@dataclass(frozen=True)
class SnapshotFigure:
    """Configurations of ``model`` at ``times``, in figure ``name``."""
    name: str
    model: str
    title: str
    times: Tuple[float, ...]


@dataclass(frozen=True)
class ShapeFigures:
    """The cantilever's Figs. 6 and 7: the models shown, the times of their snapshots."""
    name: str
    models: Tuple[str, ...]
    times: Tuple[float, ...]


@dataclass(frozen=True)
class FigureSettings:
    """``model_step``: the generalised-alpha step of the models' runs in the figures; ``paper_cpu``: the CPU
    times the paper reports (MATLAB, Athlon 1.1 GHz) per model."""
    model_step: float
    history: Optional[HistoryFigure] = None
    snapshots: Optional[SnapshotFigure] = None
    shapes: Optional[ShapeFigures] = None
    paper_cpu: Tuple[Tuple[str, int], ...] = ()


@dataclass(frozen=True)
class MechanismRecord:
    name: str                        # the command-line name
    description: str
    models: dict = field(compare=False)  # model letter -> {body: (n_elements, n_modes)}
    run: RunDefaults
    reference: ReferenceSettings
    loads: Tuple[LoadLaw, ...] = ()
    selection: Optional[SelectionSettings] = None
    fmu: Optional[FmuDefaults] = None
    sweep: Optional[StudySweep] = None
    figures: Optional[FigureSettings] = None

    @property
    def smooth_until(self):
        """The first time a load law jumps (the part of the run before it is smooth), or None."""
        jumps = [t for law in self.loads for t in law.jumps]
        return min(jumps) if jumps else None

"""Co-simulation of the project's FMUs with a speed controller.

    master   ``CoSimulation``: fixed-step Jacobi and Gauss-Seidel coupling, a variable step with rollback
    slaves   ``FmuSlave`` (an FMU through fmpy's FMU2Slave), ``LibrarySlave`` (the same model in-process)
    loops    the speed loops (SpeedController around SliderCrank or SpinUp), their monolithic references,
             and the measures of a run
The studies of these loops (the linearised loop, the stability map, fmpy's SSP runner and libcosim, the
charts) are ``ancf_studies.cosim``.
"""
from .loops import monolithic, revolution_mean, settling, speed_loop, vibration
from .master import SCHEMES, Connection, CoSimulation, CoSimulationError, VariableStep, finite_rows
from .slaves import FmuSlave, LibrarySlave

__all__ = ["CoSimulation", "CoSimulationError", "Connection", "VariableStep", "SCHEMES", "FmuSlave", "LibrarySlave",
           "speed_loop", "monolithic", "revolution_mean", "settling", "vibration", "finite_rows"]

"""Co-simulation of the project's FMUs with a speed controller.

    master   ``CoSimulation``: fixed-step Jacobi and Gauss-Seidel coupling, a variable step with rollback
    slaves   ``FmuSlave`` (an FMU through fmpy's FMU2Slave), ``LibrarySlave`` (the same model in-process)
    loops    the speed loops (SpeedController around SliderCrank or SpinUp), their monolithic references,
             and the measures of a run
    others   the same loop run by fmpy's SSP runner and by libcosim (libcosimpy)
    linear   the sampled loop around the linearised plant: closed-loop eigenvalues, growth rates
"""
from .loops import monolithic, revolution_mean, settling, speed_loop, vibration
from .master import SCHEMES, Connection, CoSimulation, CoSimulationError, VariableStep, finite_rows
from .slaves import FmuSlave, LibrarySlave

__all__ = ["CoSimulation", "CoSimulationError", "Connection", "VariableStep", "SCHEMES", "FmuSlave", "LibrarySlave",
           "speed_loop", "monolithic", "revolution_mean", "settling", "vibration", "finite_rows"]

"""A trivial pythonfmu slave, y = u: what an FMI call costs with nothing to compute.

benchmarks/fmu.py builds it twice, with pythonfmu's own binary and with ours (fmu_src/c), and
times fmi2DoStep through fmpy's FMU2Slave for both in the same run.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Trivial(Fmi2Slave):
    author = "cms-ancf-fmu benchmark"
    description = "y = u, for timing the FMI path"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="output = u"))

    def do_step(self, current_time, step_size):
        self.y = self.u
        return True

"""The shaker's drive as an FMI 2.0 co-simulation slave (pythonfmu): the system example's
disturbance source.

A sine force of fixed direction, F(t) = A g(t) sin(2 pi f t) with A = [amplitude_x,
amplitude_y, amplitude_z] [N], f = frequency [Hz] and g a raised-cosine onset over
ramp_time [s] (0 = none). The outputs at a communication point are the force at that time.
The module name is unique to this FMU (pythonfmu slaves share the host's interpreter).
"""

import math

from mgsp_wrapper_guard import RefusingSlave, refuse
from pythonfmu import Fmi2Causality, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment

_PARAMETERS = {"amplitude_x": 0.0, "amplitude_y": 0.0, "amplitude_z": 20.0, "frequency": 30.0,
               "ramp_time": 0.2}


class ShakerDrive(RefusingSlave):
    """A shaker's sine drive force [N]."""

    author = "MGSP team"
    description = "Shaker drive: a sine force [N] of fixed direction with a raised-cosine onset"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, value in _PARAMETERS.items():
            setattr(self, name, value)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self._force = [0.0, 0.0, 0.0]
        for k, axis in enumerate("xyz"):
            self.register_variable(Real(f"force_{axis}", causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda k=k: self._force[k]))

    def exit_initialization_mode(self):
        for name in ("frequency", "ramp_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                refuse(self, f"{name} = {value!r}: must be a finite number >= 0")

    def do_step(self, current_time, step_size):
        t = current_time + step_size
        ramp = 1.0 if t >= self.ramp_time else 0.5 * (1.0 - math.cos(math.pi * t / self.ramp_time))
        s = ramp * math.sin(2.0 * math.pi * self.frequency * t)
        self._force = [self.amplitude_x * s, self.amplitude_y * s, self.amplitude_z * s]
        return True

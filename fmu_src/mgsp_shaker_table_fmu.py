"""The shaker table as an FMI 2.0 co-simulation slave (pythonfmu): the system example's base.

Wrench from the isolator and the shaker's drive force in, the interface point's
displacement, velocity and acceleration (6 DOF each) out: the isolator's base motion. The
table's modes (:func:`mgsp_core.structure.table.table_modes`) are computed when the FMU is
built and carried in its resources as ``table_modes.json``, so that the slave needs only
numpy. Each communication step integrates the modal equations exactly with the forces
extrapolated from the last two communication points (``extrapolation = 1``, the default) or
held (``extrapolation = 0``).

The module name is unique to this FMU (pythonfmu slaves share the host's interpreter).
"""

import json
from pathlib import Path

import numpy as np
from mgsp_wrapper_guard import RefusingSlave, refuse
from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

_AXES = ("x", "y", "z", "rx", "ry", "rz")
_WRENCH = ("interface_fx", "interface_fy", "interface_fz", "interface_mx", "interface_my", "interface_mz")
_DRIVE = ("drive_fx", "drive_fy", "drive_fz")
_MOTION = tuple(f"interface_{k}{a}" for k in ("", "v", "a") for a in _AXES)


class ShakerTable(RefusingSlave):
    """A rigid shaker table on its suspension, six modes, driven by a shaker and an isolator."""

    author = "MGSP team"
    description = ("Shaker table (6 modes): wrench at the interface point [N, N.m] and drive force [N] "
                   "in, interface displacement, velocity and acceleration [m, rad] out")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.extrapolation = 1
        for n in _WRENCH + _DRIVE:
            setattr(self, n, 0.0)
            self.register_variable(Real(n, causality=Fmi2Causality.input, start=0.0))
        self._out = np.zeros(18)
        for k, n in enumerate(_MOTION):
            self.register_variable(Real(n, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda k=k: float(self._out[k])))
        self.register_variable(Integer("extrapolation", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="0: forces held over a step, 1: extrapolated linearly"))
        self._modes = None

    def exit_initialization_mode(self):
        if self.extrapolation not in (0, 1):
            refuse(self, f"extrapolation = {self.extrapolation!r}: must be 0 (hold) or 1 (linear)")
        with open(Path(self.resources) / "table_modes.json") as f:
            m = json.load(f)
        om, z = np.asarray(m["omega_rad_s"]), np.asarray(m["damping_ratio"])
        n = om.size
        self._k, self._c = om**2, 2.0 * z * om
        self._a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(self._k), -np.diag(self._c)]])
        self._p = np.asarray(m["phi_interface"])
        self._g = np.hstack([self._p.T, np.asarray(m["phi_drive"]).T])  # (n, 9)
        self._s = np.zeros(2 * n)  # [q, q']
        self._f_prev = None  # modal force at the previous communication point
        self._disc = {}
        self._modes = n

    def _discretise(self, h):
        """E = exp(A h) and the responses to a unit modal force held (G0) and ramped (G1)."""
        if h not in self._disc:
            lam, v = np.linalg.eig(self._a * h)
            e = (v @ np.diag(np.exp(lam)) @ np.linalg.inv(v)).real
            a_inv = np.linalg.inv(self._a)
            n = self._modes
            g0 = a_inv @ (e - np.eye(2 * n))
            g1 = a_inv @ (g0 - h * np.eye(2 * n))
            self._disc[h] = (e, g0[:, n:], g1[:, n:])
        return self._disc[h]

    def do_step(self, current_time, step_size):
        if self._modes is None:
            self.log("doStep before initialisation", Fmi2Status.error)
            return False
        u = np.array([getattr(self, n) for n in _WRENCH + _DRIVE])
        if not np.all(np.isfinite(u)):
            bad = (_WRENCH + _DRIVE)[int(np.argmax(~np.isfinite(u)))]
            self.log(f"step at t = {current_time:.9g} s refused: {bad} = {getattr(self, bad)!r} must be finite",
                     Fmi2Status.discard)
            return False
        f0 = self._g @ u
        rate = (f0 - self._f_prev) / step_size if self.extrapolation and self._f_prev is not None else 0.0 * f0
        e, g0, g1 = self._discretise(step_size)
        self._s = e @ self._s + g0 @ f0 + g1 @ rate
        self._f_prev = f0
        n = self._modes
        q, qd = self._s[:n], self._s[n:]
        f_end = f0 + rate * step_size
        self._out[:6] = self._p @ q
        self._out[6:12] = self._p @ qd
        self._out[12:] = self._p @ (f_end - self._c * qd - self._k * q)
        return True

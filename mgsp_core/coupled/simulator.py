"""The coupled FEM-DEM simulator: the reduced structure and the particle beds advanced together.

The paper's Eqs. 4-6 solved together. The modal equations are integrated exactly over each
sub-step (second-order hold on the base acceleration, the particle wrench held), the particles
by velocity Verlet with their own small step; both are sub-stepped inside each communication
step. Base motion comes in as displacement, velocity and acceleration of the rigid base
(6 DOF each) at the step start and is extrapolated inside the step by Taylor series, with the
jerk and snap of the quadratic through the last three steps' starting accelerations (the line
through two on the second step, none on the first).

Outputs are measured from the static equilibrium reached at initialisation: the particles
settled in their cells, the platform sagged under their weight and the two relaxed together,
so that a zero input gives a zero output.

Energy ledger (all in J, from the start of the run):
``work_base = structural_dissipation + particle_dissipation + delta(structure energy)
+ delta(particle energy)``; the structure energy is kinetic (absolute) plus strain energy, the
particle energy kinetic plus gravitational plus contact-elastic.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from mgsp_core.config import Design
from mgsp_core.coupled import kernels as ck
from mgsp_core.coupled.threads import thread_choice
from mgsp_core.interface import AXES
from mgsp_core.particles import kernels as dk
from mgsp_core.structure.modal import ReducedModel, reduced_model
from mgsp_core.validation import InputError

if TYPE_CHECKING:
    from mgsp_core.particles.bed import TimeStep

__all__ = ["CoupledSimulator", "StepRefused", "MAX_STRUCTURAL_STEP_S", "MIN_CONTACT_STEPS", "RELAX_TIME_S",
           "resolved_speed"]

#: longest sub-step of the modal equations without particles [s] (the ledger's quadrature)
MAX_STRUCTURAL_STEP_S = 1e-4
#: time the settled particles and the sagging platform relax together at initialisation [s]:
#: the platform starts at the static sag under the particles' weight, so the relaxation only
#: takes up the beds' own compliance. Zero input then drifts the payload by 7e-7 (25 % fill,
#: 7 cells) and 4.6e-4 (93 %, 19 cells) of the sag in 30 ms, against 1e-7 and 4.6e-4 after
#: 20 ms (the value before; tests/test_coupled_particles.py bounds it by 1e-3), and the FMU
#: starts about 8 s sooner at 93 % fill (11.3 s -> 3.3 s on a shared core)
RELAX_TIME_S = 0.005
#: fewest DEM steps per Hertz contact (at the fastest wall speed of a step) below which a step
#: is refused. At 5.2 steps per contact (0.5 of the Rayleigh time, 5 m/s) restitution was met
#: within 3.2 % (docs/studies/dem-time-step.md); the automatic step (0.3 of the Rayleigh time)
#: gives about 12 at 1 m/s, so this admits wall speeds up to about 77 m/s at 2e9 Pa and 13 m/s
#: at 6e7 Pa (10 steps, the earlier bound, refused the quick preset's X case at 0.43 m/s)
MIN_CONTACT_STEPS = 5.0


def resolved_speed(ts: TimeStep) -> float:
    """Largest impact speed [m/s] whose Hertz contact time is still >= MIN_CONTACT_STEPS DEM
    steps, from the DEM's own Hertz time (particle-particle, the shorter contact) at its design
    impact speed; t_H ~ v^(-1/5)."""
    return ts.impact_speed_m_s * (ts.hertz_s / (MIN_CONTACT_STEPS * ts.time_step_s)) ** 5


class StepRefused(InputError):
    """A communication step refused: the message names the input and why."""


def compiled(kernel, args):
    """The machine code of the numba ``kernel`` for arguments of the types of ``args``
    (compiled, or loaded from the cache, on the first use), to be called with arguments of
    those types only. Calling it skips numba's dispatch, which types every argument on every
    call: about 17 us per communication step for :func:`~mgsp_core.coupled.kernels.comm_step`
    with particles (docs/studies/speed-levers.md, twenty-eighth session). The simulator's
    arguments keep their types: they are its own arrays, updated in place, and ``h`` a float."""
    return kernel.compile(tuple(kernel.typeof_pyval(a) for a in args))


class CoupledSimulator:
    """One MGSP with its particle beds, advanced by communication steps.

    Parameters
    ----------
    design : Design
        The design; ``design.particles`` sets the fill fraction, the particle properties,
        the representative cells, the seed and the DEM time step (0 = automatic).
    reduced : ReducedModel, optional
        The reduced structural model (built when not given) of the design as its bed leaves
        it to the structure (:func:`~mgsp_core.particles.bed.carried_design`: the design
        itself unless one cell stands for all).
    """

    def __init__(self, design: Design, reduced: ReducedModel | None = None):
        self.design = design
        self.bed = None
        if design.particles.fill_fraction > 0.0:
            from mgsp_core.particles.bed import bed_from_design

            self.bed = bed_from_design(design)
        if reduced is None:
            from mgsp_core.particles.bed import carried_design

            reduced = reduced_model(design if self.bed is None else carried_design(design, self.bed))
        self.rm = reduced
        rm = self.rm
        n = rm.n_modes
        self._om2 = rm.omega_rad_s**2
        self._c = 2.0 * rm.damping_ratio * rm.omega_rad_s
        self._phi = np.ascontiguousarray(rm.phi_top)
        self._rig = np.ascontiguousarray(rm.rigid_top)
        self._part = np.ascontiguousarray(rm.participation)
        self._mr = np.ascontiguousarray(rm.reaction_base)
        self._model = (self._om2, self._c, self._phi, self._rig, self._part, self._mr)
        self._disc_cache: dict[float, tuple] = {}
        # the state (see get_state)
        self.clock = np.zeros(3)  # [time, the last two step sizes] [s]
        self.base = np.zeros((5, 6))  # base [x, v, a, the last two steps' starting a] now
        self.q = np.zeros(n)
        self.qd = np.zeros(n)
        self.wrench = np.zeros(6)
        self.ledger = np.zeros(ck.N_LEDGER)
        self.dem_acc = np.zeros(4)
        self.q_eq = np.zeros(n)
        self.wrench_eq = np.zeros(6)
        # scratch
        self._work = np.zeros((15, max(6, n)))
        self._inp = np.zeros((3, 6))
        self._v_top = np.zeros(6)
        self.out = np.zeros(24)  # outputs at the current time (see mgsp_core.coupled.kernels.outputs)
        self.threads = None  # ThreadChoice of a bed stepped in parallel
        self._comm_step = None  # ck.comm_step's machine code for this simulator's arguments
        if self.bed is not None:
            self._dt_dem = self.bed.dt  # the DEM's own choice, or design.particles.time_step_s
            self._v_limit = resolved_speed(self.bed.time_step)
            self._reach = float(np.max(np.linalg.norm(self.bed.geom.cell_pos - rm.ref_m, axis=1)))
            self._settle()
            self.threads = thread_choice(self.bed)  # serial or parallel cells, chosen by timing
        self._e_struct0 = self.structure_energy()
        self._e_part0 = self.particle_energy()

    # ------------------------------------------------------------------ set-up
    def _shift_particles(self, u: np.ndarray) -> None:
        """Move every particle with its cell's rigid displacement u (6,) about the payload CM."""
        x, start = self.bed.arrays.x, self.bed.arrays.cell_start
        cell_pos = self.bed.geom.cell_pos
        for c in range(cell_pos.shape[0]):  # (the Verlet references are relative to the cell)
            x[start[c]:start[c + 1]] += u[:3] + np.cross(u[3:], cell_pos[c] - self.rm.ref_m)

    def _weight_wrench(self) -> np.ndarray:
        """(6,) the particles' weight as a wrench at the payload CM [N, N m] (the static load)."""
        x, start = self.bed.arrays.x, self.bed.arrays.cell_start
        cell_pos, weights = self.bed.geom.cell_pos, self.bed.geom.weights
        f = np.array([0.0, 0.0, -self.bed.particle_mass_kg * self.design.structure.gravity_m_s2])
        w = np.zeros(6)
        for c in range(cell_pos.shape[0]):
            n = start[c + 1] - start[c]
            if n:
                centroid = cell_pos[c] + x[start[c]:start[c + 1]].mean(axis=0)
                w += weights[c] * n * np.concatenate([f, np.cross(centroid - self.rm.ref_m, f)])
        return w

    def _settle(self) -> None:
        """Static equilibrium: the platform sagged under the particles' weight, then particles and
        platform relaxed together, the modes critically damped meanwhile (dynamic relaxation)."""
        bed = self.bed
        bed.prm[dk.P_DT] = self._dt_dem
        p_ref = self.rm.ref_m
        q0 = (self._phi.T @ self._weight_wrench()) / self._om2
        u0 = self._phi @ q0
        self._shift_particles(u0)
        self.q[:] = q0
        self.wrench[:] = bed.prime(p_ref, u0)
        n_relax = max(1, int(round(RELAX_TIME_S / self._dt_dem)))
        h = n_relax * self._dt_dem
        model, cache = self._model, self._disc_cache
        c_relax = 2.0 * self.rm.omega_rad_s  # zeta = 1
        self._model = (self._om2, c_relax) + self._model[2:]
        self._disc_cache = {h / n_relax: tuple(ck.discretise(self.rm.omega_rad_s, np.ones(self.rm.n_modes), dt)
                                              for dt in (h / n_relax, 0.5 * h / n_relax))}
        threads = bed.prm[dk.P_THREADS]
        bed.prm[dk.P_THREADS] = 1.0  # serially: one long step that cannot be timed against the other mode
        try:
            self._advance(h, np.zeros((3, 6)))
        finally:
            self._model, self._disc_cache = model, cache
            bed.prm[dk.P_THREADS] = threads
        self.clock[:] = 0.0
        self.ledger[:] = 0.0
        self.dem_acc[:] = 0.0
        bed.arrays.overlap[:] = 0.0
        self.q_eq[:] = self.q
        self.wrench_eq[:] = self.wrench
        ck.outputs(self._model, self.base, self.q, self.qd, self.wrench, self.q_eq, self.wrench_eq,
                   self.out)

    @property
    def t(self) -> float:
        """Simulated time since initialisation [s]."""
        return float(self.clock[0])

    def _disc(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Discretisations for dt and dt/2 (cached by dt)."""
        d = self._disc_cache.get(dt)
        if d is None:
            if len(self._disc_cache) > 64:
                self._disc_cache.clear()
            w, z = self.rm.omega_rad_s, self.rm.damping_ratio
            d = (ck.discretise(w, z, dt), ck.discretise(w, z, 0.5 * dt))
            self._disc_cache[dt] = d
        return d

    # ------------------------------------------------------------------ stepping
    def substeps(self, h: float) -> int:
        """Equal sub-steps of a communication step of h [s]: the fewest no longer than the DEM
        step with particles, than MAX_STRUCTURAL_STEP_S without."""
        longest = self._dt_dem if self.bed is not None else MAX_STRUCTURAL_STEP_S
        return max(1, math.ceil(h / longest - 1e-9))

    def _advance(self, h: float, inp: np.ndarray) -> None:
        n_sub = self.substeps(h)
        if self.bed is not None:
            self.bed.prm[dk.P_DT] = h / n_sub
            bed, geom, prm = self.bed.arrays, self.bed.geom, self.bed.prm
        else:
            bed = geom = prm = None
        disc, disc_half = self._disc(h / n_sub)
        if self.threads is not None:
            self.threads.before_step()
            start = time.perf_counter()
        args = (float(h), n_sub, disc, disc_half, self._model, inp, self.base, self.clock,
                self.q, self.qd, self.wrench, self.q_eq, self.wrench_eq, self.ledger,
                bed, geom, prm, self.rm.ref_m, self.dem_acc, self._work, self.out)
        if self._comm_step is None:
            self._comm_step = compiled(ck.comm_step, args)
        self._comm_step(*args)
        if self.threads is not None:
            self.threads.after_step(time.perf_counter() - start)
        if self.bed is not None:
            self.bed.check_status()

    def check_step(self, h: float, inp: np.ndarray) -> None:
        """Refuse a step the DEM cannot resolve: wall speeds beyond what its time step allows."""
        if self.bed is None:
            return
        speed = ck.step_wall_speed(self._phi, self._rig, self.qd, inp, h, self._reach, self._v_top)
        if speed > self._v_limit:
            raise StepRefused(
                f"base motion too fast for the DEM time step: wall speed up to {speed:.3g} m/s in this "
                f"step, but a step of {self._dt_dem:.3g} s resolves impacts only up to "
                f"{self._v_limit:.3g} m/s (contact time >= {MIN_CONTACT_STEPS:g} steps); lower the base motion "
                f"or set a smaller dem_time_step")

    def step(self, h: float, base_motion: np.ndarray) -> np.ndarray:
        """Advance one communication step of h [s].

        base_motion (3, 6): the base's displacement [m, rad], velocity [m/s, rad/s] and
        acceleration [m/s^2, rad/s^2] at the step start. Returns the outputs at the step end
        (24,): payload CM displacement from equilibrium, velocity, acceleration and the
        reaction on the base (see :func:`mgsp_core.coupled.kernels.outputs`). A refused step
        (:class:`StepRefused`) changes nothing.
        """
        if not (h > 0.0 and math.isfinite(h)):
            raise StepRefused(f"step size = {h!r}: must be a finite number > 0 s")
        inp = self._inp
        inp[:] = base_motion
        if not math.isfinite(inp.sum()):
            row, col = np.argwhere(~np.isfinite(inp))[0]
            kind = ("displacement", "velocity", "acceleration")[row]
            raise StepRefused(f"base_{('', 'v', 'a')[row]}{AXES[col]} = {float(inp[row, col])!r}: "
                             f"the base {kind} must be finite")
        self.check_step(h, inp)
        self._advance(h, inp)
        return self.out

    def drive_axis(self, h: float, axis: int, motion: np.ndarray) -> np.ndarray:
        """Advance ``motion.shape[1]`` communication steps of h [s], the base moving along one
        axis only (index into AXES): ``motion`` (3, n) its displacement [m or rad], velocity
        and acceleration at each step's start. Returns (6, n) the payload CM displacement from
        equilibrium [m, rad] at each step's end: a stepped or swept sine on one input axis,
        driven directly instead of through the FMU."""
        base = np.zeros((3, 6))
        y = np.empty((6, motion.shape[1]))
        for k in range(motion.shape[1]):
            base[:, axis] = motion[:, k]
            y[:, k] = self.step(h, base)[:6]
        return y

    def payload_motion(self) -> np.ndarray:
        """(3, 6) payload CM displacement [m, rad], velocity and acceleration from equilibrium."""
        return self.out[:18].reshape(3, 6)

    def base_reaction(self) -> np.ndarray:
        """(6,) force [N] and moment [N m] the isolator exerts on the base, about the base
        platform's centre, from static equilibrium (its weight excluded)."""
        return self.out[18:24]

    def leg_response(self) -> tuple[np.ndarray, float]:
        """The bellows' elongations (6,) [m] and the largest bending rotation across a flexural
        hinge [rad], both from equilibrium (the sag under gravity excluded), now."""
        rm, stroke = self.rm, np.empty(6)
        hinge = ck.leg_response(rm.stroke_modal, rm.stroke_rigid, rm.hinge_modal, rm.hinge_rigid,
                                self.q, self.q_eq, self.base[0], stroke)
        return stroke, hinge

    def structure_energy(self) -> float:
        """Kinetic (absolute) plus strain energy of the structure [J]."""
        return float(ck._structure_energy(self._model, self.q, self.qd, self.base[1]))

    def particle_energy(self) -> float:
        """Kinetic, gravitational and contact-elastic energy of the particles [J] (0 without)."""
        return self.bed.energy()["total_j"] if self.bed is not None else 0.0

    def structural_dissipation(self) -> float:
        """Energy dissipated by the structure's modal damping since initialisation [J]."""
        return float(self.ledger[ck.L_DISS_STRUCT])

    def particle_dissipation(self) -> float:
        """Energy dissipated in the particle contacts since initialisation [J]."""
        return float(self.dem_acc[dk.A_DN] + self.dem_acc[dk.A_DT] + self.dem_acc[dk.A_DR])

    def particle_kinetic_energy(self) -> float:
        """Translational and rotational kinetic energy of the particles [J] (0 without)."""
        return 0.0 if self.bed is None else self.bed.kinetic_energy()

    def max_overlap_ratio(self) -> float:
        """The largest contact overlap over the particle radius in any simulated cell since
        initialisation [-] (0 without particles); Hertz's law assumes it small (see
        :data:`mgsp_core.config.OVERLAP_BOUND`)."""
        return 0.0 if self.bed is None else float(self.bed.arrays.overlap.max())

    def contact_count(self) -> int:
        """Contacts (particle-particle and particle-wall) in the simulated cells at the last step."""
        return 0 if self.bed is None else int(ck.contact_count(self.bed.arrays, self.bed.prm))

    def energy_ledger(self) -> dict:
        """The run's energy ledger [J] and its relative residual."""
        d_part = self.particle_dissipation()
        led = {
            "work_base_j": float(self.ledger[ck.L_WORK_BASE]),
            "structural_dissipation_j": self.structural_dissipation(),
            "particle_dissipation_j": d_part,
            "particle_dissipation_normal_j": float(self.dem_acc[dk.A_DN]),
            "particle_dissipation_tangential_j": float(self.dem_acc[dk.A_DT]),
            "particle_dissipation_rolling_j": float(self.dem_acc[dk.A_DR]),
            "structure_energy_change_j": self.structure_energy() - self._e_struct0,
            "particle_energy_change_j": self.particle_energy() - self._e_part0,
            "work_particles_on_platform_j": float(self.ledger[ck.L_WORK_PARTICLES]),
            "work_walls_on_particles_j": float(self.dem_acc[dk.A_WORK]),
        }
        rhs = (led["structural_dissipation_j"] + d_part + led["structure_energy_change_j"]
               + led["particle_energy_change_j"])
        scale = max(abs(led["work_base_j"]), abs(led["structural_dissipation_j"]) + d_part, 1e-300)
        led["residual_relative"] = (led["work_base_j"] - rhs) / scale
        return led

    # ------------------------------------------------------------------ state
    _STATE = ("clock", "base", "q", "qd", "wrench", "ledger", "dem_acc", "q_eq", "wrench_eq", "out")

    def get_state(self) -> dict:
        """A copy of the whole state: time, base, modal states, particles, contacts, ledger."""
        state = {k: getattr(self, k).copy() for k in self._STATE}
        state["energy0"] = np.array([self._e_struct0, self._e_part0])
        if self.bed is not None:
            state.update({f"bed_{k}": v for k, v in self.bed.get_state().items()})
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` (checked first: nothing changes on error)."""
        own = self.get_state()
        if set(own) != set(state):
            raise ValueError(f"state keys {sorted(state)} do not match {sorted(own)}")
        for k, v in own.items():
            arr = np.asarray(state[k])
            if arr.shape != v.shape or arr.dtype != v.dtype:
                raise ValueError(f"state[{k!r}] is {arr.dtype}{arr.shape}, expected {v.dtype}{v.shape}")
        for k in self._STATE:
            np.copyto(getattr(self, k), state[k])
        self._e_struct0, self._e_part0 = (float(x) for x in state["energy0"])
        if self.bed is not None:
            self.bed.set_state({k[4:]: v for k, v in state.items() if k.startswith("bed_")})

"""The standard particle-damper experiment: a cell (or a patch of cells) shaken sinusoidally.

The walls move as ``u_axis(t) = A sin(2 pi f t)`` (z or x); the particles start from their
settled bed at rest.  Reported: the energy ledger (work done by the walls = dissipated in
normal + tangential + rolling contacts + change of particle energy), the mean dissipated
power over the second half of the run, and the effective loss factor

    eta = P_mean / (pi f M_p V^2),   V = 2 pi f A,

the energy dissipated per cycle over 2 pi times the peak kinetic energy of the particle
mass M_p moving rigidly with the walls.  Compute only; plotting is in the harness.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from mgsp_core.config import Design
from mgsp_core.particles import honeycomb
from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import ParticleBed, patch_bed
from mgsp_core.validation import check_choice, check_integer, check_positive

__all__ = ["CellExperiment", "CellResult", "run_cell_experiment", "sideways_mass"]


@dataclass(frozen=True)
class CellExperiment:
    """Settings of a shaken-cell run (SI units)."""

    fill_fraction: float
    axis: str = "z"
    amplitude_m: float = 1e-3
    frequency_hz: float = 30.0
    duration_s: float = 0.1
    cells: int = 1
    #: energy snapshots per run (for the plot), half of them in each half of the run
    samples: int = 400

    def __post_init__(self):
        check_choice("axis", self.axis, ("z", "x"))
        for name in ("amplitude_m", "frequency_hz", "duration_s"):
            check_positive(name, getattr(self, name))
        check_integer("cells", self.cells, 1, 10000)
        check_integer("samples", self.samples, 2)


@dataclass
class CellResult:
    """Result of :func:`run_cell_experiment`; energies in J, powers in W."""

    experiment: CellExperiment
    settings: dict
    input_work_j: float
    dissipated_normal_j: float
    dissipated_tangential_j: float
    dissipated_rolling_j: float
    particle_energy_change_j: float
    mean_dissipated_power_w: float
    loss_factor: float
    particle_steps: int
    wall_time_s: float
    bed_height_m: float
    solid_fraction: float
    #: (n, 10): t [s], cumulative work, D_n, D_t, D_r [J], energies (5) [J] (see
    #: :func:`mgsp_core.particles.kernels.shake_run`)
    history: np.ndarray = dataclasses.field(repr=False)

    @property
    def ledger_residual_j(self) -> float:
        return (self.input_work_j - self.dissipated_normal_j - self.dissipated_tangential_j
                - self.dissipated_rolling_j - self.particle_energy_change_j)

    def to_json(self) -> dict:
        """The ``mgsp cell --json`` contract."""
        return {
            "settings": dict(self.settings),
            "mean_dissipated_power_w": self.mean_dissipated_power_w,
            "loss_factor": self.loss_factor,
            "ledger": {
                "input_work_j": self.input_work_j,
                "dissipated_normal_j": self.dissipated_normal_j,
                "dissipated_tangential_j": self.dissipated_tangential_j,
                "dissipated_rolling_j": self.dissipated_rolling_j,
                "particle_energy_change_j": self.particle_energy_change_j,
            },
            "performance": {"particle_steps": self.particle_steps,
                            "wall_time_s": self.wall_time_s},
            "experiment": {
                "fill_fraction": self.experiment.fill_fraction, "axis": self.experiment.axis,
                "amplitude_m": self.experiment.amplitude_m,
                "frequency_hz": self.experiment.frequency_hz,
                "duration_s": self.experiment.duration_s, "cells": self.experiment.cells,
                "bed_height_m": self.bed_height_m, "solid_fraction": self.solid_fraction,
                "ledger_residual_j": self.ledger_residual_j,
            },
        }


def shake(bed: ParticleBed, axis: int, amplitude_m: float, frequency_hz: float,
          nsteps: int, samples: int = 0, check_escape: bool = False, t0_s: float = 0.0,
          acc: np.ndarray | None = None):
    """Shake a primed bed, its walls at ``u[axis] = amplitude_m sin(2 pi frequency_hz t)``,
    for ``nsteps`` steps from time ``t0_s`` [s].

    ``acc`` (4,) [J], accumulated in place, continues a shake that ran until ``t0_s``
    (zeros when None).  A history row (as :attr:`CellResult.history`) is taken every
    ``nsteps // samples`` steps (none when ``samples`` is 0).  Returns (acc, history, the
    worst escape [m] of :func:`mgsp_core.particles.kernels.shake_run`, wall time of the
    kernel [s], which includes compilation on the first call).
    """
    omega = 2.0 * math.pi * frequency_hz
    acc = np.zeros(4) if acc is None else acc
    wrench = np.zeros(6)
    every = max(1, nsteps // samples) if samples else 0
    hist = np.zeros((nsteps // every if every else 0, 10))
    p_ref = np.zeros(3)
    t0 = time.perf_counter()
    worst = dk.shake_run(bed.arrays, bed.geom, bed.prm, p_ref, axis, amplitude_m, omega, t0_s,
                         nsteps, every, acc, wrench, hist, check_escape)
    wall = time.perf_counter() - t0
    bed.check_status()
    return acc, hist, worst, wall


def _warm_up():
    """Compile (or load) the kernels on a tiny bed so that timings exclude compilation."""
    bed = dk.allocate_bed(np.array([0]))
    geom = dk.Geom(np.zeros((1, 3)), honeycomb.wall_normals(np.zeros(1)), np.ones(1))
    dk.shake_run(bed, geom, np.ones(dk.N_PRM), np.zeros(3), 2, 0.0, 1.0, 0.0, 1, 1,
                 np.zeros(4), np.zeros(6), np.zeros((1, 10)), True)


def run_cell_experiment(design: Design, exp: CellExperiment) -> CellResult:
    """Run the shaken-cell experiment for ``design``'s honeycomb and particle settings."""
    p = dataclasses.replace(design.particles, fill_fraction=exp.fill_fraction)
    design = dataclasses.replace(design, particles=p)
    v_wall = 2.0 * math.pi * exp.frequency_hz * exp.amplitude_m
    g = design.structure.gravity_m_s2
    impact = 2.0 * v_wall + math.sqrt(2.0 * g * design.top_platform.core_height_m)
    bed = patch_bed(design, exp.cells, impact_speed_m_s=impact)
    axis = 2 if exp.axis == "z" else 0
    bed.prime(np.zeros(3))
    e0 = bed.energy()["total_j"]
    dt = bed.dt
    nsteps = max(2, int(round(exp.duration_s / dt)))
    half = nsteps // 2
    _warm_up()
    acc, hist1, _, w1 = shake(bed, axis, exp.amplitude_m, exp.frequency_hz, half,
                              exp.samples // 2)
    d_half = acc[1:].sum()
    rest = nsteps - half
    acc, hist2, _, w2 = shake(bed, axis, exp.amplitude_m, exp.frequency_hz, rest,
                              exp.samples - exp.samples // 2, t0_s=half * dt, acc=acc)
    e1 = bed.energy()["total_j"]
    d_end = acc[1:].sum()
    t_second = rest * dt
    p_mean = (d_end - d_half) / t_second
    mass = bed.represented_mass_kg
    eta = p_mean / (math.pi * exp.frequency_hz * mass * v_wall ** 2) if mass > 0 else 0.0
    settings = {
        "cell_size_m": design.top_platform.cell_size_m,
        "cell_height_m": design.top_platform.core_height_m,
        "wall_thickness_m": design.top_platform.foil_thickness_m,
        "particle_diameter_m": p.diameter_m,
        "particle_density_kg_m3": p.density_kg_m3,
        "youngs_modulus_pa": p.youngs_modulus_pa,
        "poisson_ratio": p.poisson_ratio,
        "restitution": p.restitution,
        "friction": p.friction,
        "time_step_s": dt,
        "particles": bed.n_particles,
    }
    return CellResult(
        experiment=exp, settings=settings,
        input_work_j=float(acc[dk.A_WORK]), dissipated_normal_j=float(acc[dk.A_DN]),
        dissipated_tangential_j=float(acc[dk.A_DT]), dissipated_rolling_j=float(acc[dk.A_DR]),
        particle_energy_change_j=float(e1 - e0), mean_dissipated_power_w=float(p_mean),
        loss_factor=float(eta), particle_steps=int(nsteps * bed.n_particles),
        wall_time_s=w1 + w2, bed_height_m=bed.bed_height_m, solid_fraction=bed.solid_fraction,
        history=np.vstack([hist1, hist2]))


def sideways_mass(bed: ParticleBed, level_m_s2: float, frequency_hz: float, cycles: float = 8.0,
                  ramp_cycles: float = 2.0) -> tuple[float, float]:
    """How much of a bed's mass a sideways wall motion carries.

    The walls of a primed bed at rest move along x as ``a(t) = -level sin(2 pi f t)`` times a
    C2 taper over the first `ramp_cycles` (its derivatives left out), for `cycles` cycles;
    over the last half, the fundamental of the particles' force on the walls along x, F, is
    fitted against that of the walls' acceleration: ``F = -(m_eff a + c v)``.

    Parameters
    ----------
    bed : ParticleBed
        Primed (:meth:`ParticleBed.prime` at the origin), the platform frame at the origin.
    level_m_s2 : float
        Acceleration amplitude of the walls [m/s^2], > 0.
    frequency_hz : float
        [Hz], > 0.
    cycles, ramp_cycles : float
        Record and taper length [cycles], cycles > 2 ramp_cycles.

    Returns
    -------
    (float, float)
        ``m_eff`` over the bed's represented mass [-] (1: the bed moves rigidly with its walls;
        2/7: free spheres rolling without slip on the floor, whose friction carries 2/7 of
        m a for I = 2/5 m r^2) and the loss factor ``c / (2 pi f m)`` [-].
    """
    check_positive("level_m_s2", level_m_s2)
    check_positive("frequency_hz", frequency_hz)
    if not cycles > 2.0 * ramp_cycles:
        raise ValueError(f"cycles = {cycles!r} must exceed twice ramp_cycles = {ramp_cycles!r}")
    w = 2.0 * math.pi * frequency_hz
    amp = level_m_s2 / w ** 2
    n = int(round(cycles / frequency_hz / bed.dt))
    t = (np.arange(n) + 1) * bed.dt
    s = np.clip(t * frequency_hz / ramp_cycles, 0.0, 1.0)
    env = s ** 3 * (10.0 - 15.0 * s + 6.0 * s ** 2)
    x, v, a = amp * env * np.sin(w * t), amp * env * w * np.cos(w * t), -amp * env * w ** 2 * np.sin(w * t)
    p_ref = np.zeros(3)
    u, ud, udd, out, acc = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(4)
    force = np.empty(n)
    for k in range(n):
        u[0], ud[0], udd[0] = x[k], v[k], a[k]
        bed.step(p_ref, u, ud, udd, out, acc)
        force[k] = out[0]
    half = slice(n // 2, n)
    basis = np.column_stack([np.sin(w * t[half]), np.cos(w * t[half]), np.ones(n - n // 2)])
    (fs, fc, _), *_ = np.linalg.lstsq(basis, force[half], rcond=None)
    # a = -level sin: F = -(m_eff a + c v) = level (m_eff sin - c / w cos)
    mass = bed.represented_mass_kg
    return float(fs / level_m_s2 / mass), float(-fc / level_m_s2 / mass)

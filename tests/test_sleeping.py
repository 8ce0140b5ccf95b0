"""Sleeping cells: a calm, quiet cell moves as a rigid added mass and wakes in the step its
walls cross a limit; off resonance the coupled response equals the full DEM's."""

import dataclasses
import math

import numpy as np
import pytest

from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import bed_from_design


def calm_bed(design):
    b = bed_from_design(design, fill=0.25)
    b.prm[dk.P_SLEEP_N] = 20  # short calm period: the test steps from Python
    b.prime(np.zeros(3))
    return b


@pytest.fixture(scope="module")
def bed(design):
    return calm_bed(design)


def step(bed, udd, n=1):
    z = np.zeros(6)
    out, acc = np.zeros(6), np.zeros(4)
    for _ in range(n):
        bed.step(np.zeros(3), z, z, np.asarray(udd, dtype=float), out, acc)
    return out, acc


def test_calm_quiet_cells_sleep_and_carry_weight_and_inertia(bed, design):
    g = design.structure.gravity_m_s2
    step(bed, np.zeros(6), 25)
    assert np.all(bed.arrays.sleep == 1)
    # asleep, the bed is a rigid mass: the walls carry m (g + a_z) and m a_x
    a = np.array([0.3, 0.0, -0.4 * g, 0.0, 0.0, 0.0])
    a[0] = 0.4 * bed.prm[dk.P_SLEEP_AH]
    out, acc = step(bed, a)
    assert np.all(bed.arrays.sleep == 1)
    m = bed.represented_mass_kg
    assert out[0] == pytest.approx(-m * a[0], rel=1e-12)
    assert out[2] == pytest.approx(-m * (g + a[2]), rel=1e-12)
    assert acc[1:].tolist() == [0.0, 0.0, 0.0]


def test_kinetic_energy_is_energys_kinetic_parts_bitwise(design):
    """The kinetic-only sum (the FMU's output at every step) is energy()'s kinetic plus
    rotational parts, bit for bit, asleep and awake."""
    bed = calm_bed(design)
    step(bed, np.zeros(6), 25)
    assert np.all(bed.arrays.sleep == 1)
    a, v = np.zeros(6), np.array([1e-3, 0.0, 2e-3, 0.0, 0.0, 0.05])  # [m/s, rad/s]
    a[0] = 0.4 * bed.prm[dk.P_SLEEP_AH]
    out, acc = np.zeros(6), np.zeros(4)
    bed.step(np.zeros(3), np.zeros(6), v, a, out, acc)  # asleep, moving with the walls
    assert np.all(bed.arrays.sleep == 1)
    e = bed.energy()
    assert bed.kinetic_energy() == e["kinetic_j"] + e["rotational_j"] > 0.0
    a[0] = 2.0 * bed.prm[dk.P_SLEEP_AH]
    step(bed, a, 20)  # awake
    assert np.all(bed.arrays.sleep == 0)
    e = bed.energy()
    assert bed.kinetic_energy() == e["kinetic_j"] + e["rotational_j"] > 0.0


@pytest.mark.parametrize("axis, limit", [(2, dk.P_SLEEP_AV), (0, dk.P_SLEEP_AH)])
def test_cell_wakes_in_the_step_its_walls_cross_a_limit(bed, axis, limit):
    step(bed, np.zeros(6), 25)
    assert np.all(bed.arrays.sleep == 1)
    sign = -1.0 if axis == 2 else 1.0  # downward lifts the bed; sideways slides it
    below = np.zeros(6)
    below[axis] = sign * 0.99 * bed.prm[limit]
    step(bed, below)
    assert np.all(bed.arrays.sleep == 1)
    above = np.zeros(6)
    above[axis] = sign * 1.01 * bed.prm[limit]
    step(bed, above)
    assert np.all(bed.arrays.sleep == 0)


def _sim(design, reduced, sleep_fraction):
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.25, representative_cells=7, sleep_fraction=sleep_fraction))
    return CoupledSimulator(d, reduced)


def _drive(sim, f_hz, amp, t_end, axis, h=1e-4):
    """Base sine along `axis` from rest (C2 amplitude taper over 3 cycles); payload outputs and
    the fraction of cells asleep at each step."""
    w = 2 * math.pi * f_hz
    ramp = 3.0 / f_hz
    inp = np.zeros((3, 6))
    ys, asleep = [], []
    for _ in range(round(t_end / h)):
        t = sim.t
        s = min(t / ramp, 1.0)
        e = s ** 3 * (10 - 15 * s + 6 * s * s)
        ed = 30 * s * s * (1 - s) ** 2 / ramp
        edd = 60 * s * (1 - s) * (1 - 2 * s) / ramp ** 2
        x, xd, xdd = math.sin(w * t), w * math.cos(w * t), -w * w * math.sin(w * t)
        inp[:, axis] = amp * e * x, amp * (ed * x + e * xd), amp * (edd * x + 2 * ed * xd + e * xdd)
        ys.append(sim.step(h, inp)[:6].copy())
        asleep.append(sim.bed.arrays.sleep.mean() if sim.bed is not None else 0.0)
    return np.array(ys), np.array(asleep)


def _asleep_against_full_dem(sim_of, f, amp, t_end, axis, h=1e-4, last_s=0.05):
    """The fundamental (cos, sin) of the payload's motion along `axis` over the last `last_s`
    of a base sine from rest, with the cells never sleeping (``sim_of(0.0)``) and with
    sleeping (``sim_of(0.5)``), the fraction of cells asleep at each step of each run, and the
    two simulators."""
    runs, sims = [], []
    for sleep_fraction in (0.0, 0.5):
        sims.append(sim_of(sleep_fraction))
        y, asleep = _drive(sims[-1], f, amp, t_end, axis, h)
        t = (np.arange(y.shape[0]) + 1) * h
        m = t > t[-1] - last_s
        basis = np.column_stack([np.cos(2 * math.pi * f * t[m]), np.sin(2 * math.pi * f * t[m])])
        runs.append((np.linalg.lstsq(basis, y[m, axis], rcond=None)[0], asleep))
    (ph_full, awake), (ph_slept, asleep) = runs
    return ph_full, ph_slept, awake, asleep, sims


def test_off_resonance_response_equals_full_dem(design, reduced):
    """Z at 60 Hz, 3e-5 m: about 0.15 g at the cells, below the lift-off limit (0.5 g). The
    fundamental of the payload's Z motion over the last 0.05 s within 0.5 % of the full DEM's."""
    ph_full, ph_slept, awake, asleep, _ = _asleep_against_full_dem(
        lambda sleep_fraction: _sim(design, reduced, sleep_fraction), 60.0, 3e-5, 0.15, 2)
    assert awake.max() == 0.0 and asleep[-500:].min() == 1.0
    assert np.linalg.norm(ph_slept - ph_full) <= 5e-3 * np.linalg.norm(ph_full)


def test_sleeping_bed_is_the_locked_bed_of_the_linear_model(design, reduced):
    """Z at 15 Hz, 3e-4 m from rest (about 0.36 g at the cells): the cells fall asleep while the
    input builds up and stay so, and the payload's Z motion equals that of the locked-bed design
    (the same represented bed rigidly added to the payload, no particles: the structural model
    alone) to 1e-4 of its largest value over the last half (measured 1.7e-5: the sleeping
    bed's added mass is lagged by one DEM step, O(omega dt m_bed / M) = 1e-5)."""
    from mgsp_core.particles.bed import locked_bed_design

    sim = _sim(design, reduced, 0.5)
    y, asleep = _drive(sim, 15.0, 3e-4, 0.3, 2)
    y_locked, _ = _drive(CoupledSimulator(locked_bed_design(sim.design)), 15.0, 3e-4, 0.3, 2)
    late = slice(y.shape[0] // 2, None)
    assert asleep[late].min() == 1.0
    z, z_locked = y[late, 2], y_locked[late, 2]
    assert np.abs(z - z_locked).max() <= 1e-4 * np.abs(z_locked).max()


def test_sideways_motion_keeps_rolling_spheres_awake(design, reduced):
    """Without rolling friction spheres roll under any sideways acceleration (the full DEM's X
    response at 60 Hz, 1e-5 m, differs by about 4 % from a rigid bed's): X input never sleeps
    a bed that can roll (25 % fill)."""
    _, asleep = _drive(_sim(design, reduced, 0.5), 60.0, 1e-5, 0.08, 0)
    assert asleep.max() == 0.0


def test_jammed_bed_sleeps_below_its_sliding_limit(design):
    """A bed with less than a diameter above it (93 % fill) cannot roll: its sideways sleep
    limit is the sliding one, sleep_fraction x min(friction, wall friction) x g, where a bed
    that can roll (25 %) keeps the rolling floor; it sleeps under a sideways acceleration
    below that limit and wakes in the step its walls cross it."""
    from mgsp_core.particles.bed import SLEEP_ROLL_FLOOR

    p, g = design.particles, design.structure.gravity_m_s2
    loose, dense = calm_bed(design), bed_from_design(design, fill=0.93, representative=1)
    assert (loose.jammed, dense.jammed) == (False, True)
    assert loose.prm[dk.P_SLEEP_AH] == pytest.approx(p.sleep_fraction * SLEEP_ROLL_FLOOR * g, rel=1e-12)
    assert dense.prm[dk.P_SLEEP_AH] == pytest.approx(p.sleep_fraction * min(p.friction, p.wall_friction) * g,
                                                     rel=1e-12)
    assert dense.prm[dk.P_SLEEP_AV] == loose.prm[dk.P_SLEEP_AV]
    dense.prm[dk.P_SLEEP_N] = 20
    dense.prime(np.zeros(3))
    sideways = np.zeros(6)
    sideways[0] = 0.99 * dense.prm[dk.P_SLEEP_AH]
    step(dense, sideways, 25)
    assert np.all(dense.arrays.sleep == 1)
    sideways[0] = 1.01 * dense.prm[dk.P_SLEEP_AH]
    step(dense, sideways)
    assert np.all(dense.arrays.sleep == 0)


def test_jammed_bed_off_resonance_sideways_equals_full_dem(design, reduced):
    """X at 60 Hz, 5e-6 m at 93 % fill (0.07 g at the base, less at the cells, below the jammed
    bed's sliding limit of 0.15 g): the cells fall asleep, the fundamental of the payload's X
    motion over the last 0.05 s lies within 0.5 % of the full DEM's (measured 0.30 %), and the
    energy ledger closes through the falling asleep as the full DEM's does (residuals 1.66e-3
    and 1.87e-3 of the input work: the DEM's own at its automatic step, bounded by 5e-3)."""
    def sim_of(sleep_fraction):
        return CoupledSimulator(dataclasses.replace(design, particles=dataclasses.replace(
            design.particles, fill_fraction=0.93, representative_cells=7, sleep_fraction=sleep_fraction)), reduced)

    ph_full, ph_slept, awake, asleep, sims = _asleep_against_full_dem(sim_of, 60.0, 5e-6, 0.15, 0)
    assert awake.max() == 0.0 and asleep[-100:].min() == 1.0
    assert np.linalg.norm(ph_slept - ph_full) <= 5e-3 * np.linalg.norm(ph_full)
    full, slept = (abs(sim.energy_ledger()["residual_relative"]) for sim in sims)
    assert slept < 5e-3 and slept <= full + 2e-4, (slept, full)


def test_ledger_closes_while_cells_sleep_and_wake(design, reduced):
    """30 Hz, 3e-5 m from rest: the cells sleep while the response builds up, then wake near
    resonance; the energy ledger closes to 1e-3 through the transitions."""
    sim = _sim(design, reduced, 0.5)
    _, asleep = _drive(sim, 30.0, 3e-5, 0.25, 2)
    assert asleep.max() == 1.0 and asleep.min() == 0.0
    led = sim.energy_ledger()
    assert led["particle_dissipation_j"] > 0.0
    assert abs(led["residual_relative"]) < 1e-3, led


def test_one_cell_for_all_carries_the_spread_of_the_cells_rigidly(design):
    """One cell standing for every cell (``representative_cells`` 1): its weight puts the whole
    bed at the centre, so the cells' spread inertia rides rigidly with the payload
    (:func:`~mgsp_core.particles.bed.carried_design`). The locked bed's inertia then equals
    that of 7 moment-matched cells to the packings' scatter (measured 1.2e-4 of the largest
    component at 25 % fill; the spread itself is 3.7 % of it), and a sleeping bed under thetaX
    (rolling friction 0.2, so that sideways walls let the cell sleep; 15 Hz, 1e-4 rad from
    rest) moves the payload as that locked bed does, to 2e-4 of its largest rotation
    (measured 6.6e-5; without the carried spread 1.4e-2)."""
    from mgsp_core.particles.bed import carried_design, locked_bed_design

    def with_cells(k, **kw):
        return dataclasses.replace(design, particles=dataclasses.replace(
            design.particles, fill_fraction=0.25, representative_cells=k, **kw))

    one, seven = locked_bed_design(with_cells(1)), locked_bed_design(with_cells(7))
    i1, i7 = np.array(one.payload.inertia_kgm2), np.array(seven.payload.inertia_kgm2)
    assert one.payload.mass_kg == pytest.approx(seven.payload.mass_kg, rel=1e-12)
    assert np.abs(i1 - i7).max() <= 5e-4 * np.abs(i7).max()
    d = with_cells(1, rolling_friction=0.2)
    sim = CoupledSimulator(d)
    spread = sim.bed.spread_inertia_kgm2
    assert spread[0, 0] >= 0.02 * i7[0, 0]
    assert carried_design(with_cells(7), bed_from_design(with_cells(7))) == with_cells(7)
    y, asleep = _drive(sim, 15.0, 1e-4, 0.3, 3)
    y_locked, _ = _drive(CoupledSimulator(locked_bed_design(d)), 15.0, 1e-4, 0.3, 3)
    late = slice(y.shape[0] // 2, None)
    assert asleep[late].min() == 1.0
    rx, rx_locked = y[late, 3], y_locked[late, 3]
    assert np.abs(rx - rx_locked).max() <= 2e-4 * np.abs(rx_locked).max()

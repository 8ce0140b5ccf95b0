"""The coupled simulator with particles: equilibrium, energy ledger, state, refusal of steps
the DEM cannot resolve."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import shake

from mgsp_core.coupled import kernels as ck
from mgsp_core.coupled.simulator import CoupledSimulator, StepRefused
from mgsp_core.structure.geometry import suspended_body


@pytest.fixture(scope="module")
def psim(design, reduced):
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.25, representative_cells=7))
    return CoupledSimulator(d, reduced)


@pytest.fixture
def fresh(psim):
    """The module's simulator, put back to its initial state after the test."""
    state = psim.get_state()
    yield psim
    psim.set_state(state)


def test_static_sag_under_particle_weight(psim, design):
    """The platform sags by m_p g / K_z under the particles (isotropic suspension: K_z = m w^2)."""
    sag = (psim.rm.phi_top @ psim.q_eq)[2]
    m_p = psim.bed.represented_mass_kg
    k_z = suspended_body(design).mass_kg * (2 * math.pi * design.design.target_frequency_hz) ** 2
    assert m_p > 0.1
    assert sag == pytest.approx(-m_p * design.structure.gravity_m_s2 / k_z, rel=0.03)


def test_zero_input_gives_zero_output(fresh):
    sag = abs((fresh.rm.phi_top @ fresh.q_eq)[2])
    ys = shake(fresh, 300, amp=0.0)
    assert np.max(np.abs(ys[:, :3])) < 1e-3 * sag, "payload drift at rest"


def test_zero_input_gives_zero_output_dense_bed(design, reduced):
    """At 93 % fill the bed creeps most (4.6e-4 of the sag in 30 ms at 19 cells)."""
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.93, representative_cells=7))
    sim = CoupledSimulator(d, reduced)
    sag = abs((sim.rm.phi_top @ sim.q_eq)[2])
    ys = shake(sim, 300, amp=0.0)
    assert np.max(np.abs(ys[:, :3])) < 1e-3 * sag, "payload drift at rest"


def test_energy_ledger_closes_with_particles(fresh):
    shake(fresh, 400, amp=3e-4, f_hz=60.0)  # about 1.5 g at the cells: awake
    led = fresh.energy_ledger()
    assert led["particle_dissipation_j"] > 0.0
    assert abs(led["residual_relative"]) < 5e-3, led  # second order in the DEM step (test_cell_experiment)
    # the two sides of the wall contacts agree
    assert led["work_particles_on_platform_j"] == pytest.approx(-led["work_walls_on_particles_j"], rel=1e-2)


def test_state_restore_bitwise_with_particles(fresh):
    shake(fresh, 50)
    saved = fresh.get_state()
    y1 = shake(fresh, 50)
    fresh.set_state(saved)
    y2 = shake(fresh, 50)
    assert np.array_equal(y1, y2)


def test_compiled_step_is_numbas_dispatched_call(fresh):
    """The step through comm_step's compiled entry point (``simulator.compiled``) is numba's
    dispatched call, bit for bit, on a bed shaken above lift-off (1.1 g)."""
    entry = fresh._comm_step
    assert entry is not None and entry is not ck.comm_step
    saved, d0 = fresh.get_state(), fresh.particle_dissipation()
    y1 = shake(fresh, 60, amp=3e-4)
    assert fresh.particle_dissipation() > d0  # the particles took part
    fresh.set_state(saved)
    fresh._comm_step = ck.comm_step
    try:
        y2 = shake(fresh, 60, amp=3e-4)
    finally:
        fresh._comm_step = entry
    np.testing.assert_array_equal(y1, y2)


def test_too_fast_base_motion_refused_without_change(fresh):
    before = fresh.get_state()
    inp = np.zeros((3, 6))
    inp[1, 2] = 2.0 * fresh._v_limit  # base velocity beyond what the DEM step resolves
    with pytest.raises(StepRefused, match="too fast for the DEM time step"):
        fresh.step(1e-4, inp)
    after = fresh.get_state()
    assert all(np.array_equal(before[k], after[k]) for k in before)


def test_rolling_bed_carries_its_mass_whole_vertically_and_two_sevenths_sideways(design):
    """The rolling monolayer's added mass: with every share 1 the point masses give the locked
    bed's rigid body but for the spheres' own rotary inertia (exactly, to rounding); with
    ROLLING_SHARE its translational block is m_bed diag(2/7, 2/7, 1). Its model lies between
    the empty platform's and the locked bed's, at 2/7 of the way from the one to the other at
    5 Hz along X (the quasi-static limit, where |H| - 1 grows with the suspended mass; 3 %:
    the rotations' share differs) and all the way along Z (0.1 %)."""
    from mgsp_core.particles import kernels as dk
    from mgsp_core.particles.bed import ROLLING_SHARE, bed_from_design, locked_bed_design, rolling_bed_model
    from mgsp_core.structure.modal import modal_transmissibility, reduced_model

    filled = dataclasses.replace(design, particles=dataclasses.replace(design.particles, fill_fraction=0.25,
                                                                       representative_cells=7))
    bed = bed_from_design(filled)
    assert bed.monolayer and not bed_from_design(filled, fill=0.5).monolayer
    ref = np.array([0.0, 0.0, 0.3])
    rigid = bed.rigid_body().mass_matrix(ref)
    points = bed.mass_matrix(ref)
    rotary = bed.prm[dk.P_I] * np.dot(bed.weights, np.diff(bed.arrays.cell_start))
    np.testing.assert_allclose(points + np.diag([0, 0, 0, rotary, rotary, rotary]), rigid,
                               rtol=1e-10, atol=1e-12 * np.abs(rigid).max())
    rolling = bed.mass_matrix(ref, ROLLING_SHARE)
    m = bed.represented_mass_kg
    np.testing.assert_allclose(np.diag(rolling)[:3], [2 / 7 * m, 2 / 7 * m, m], rtol=1e-12)
    empty = dataclasses.replace(filled, particles=dataclasses.replace(filled.particles, fill_fraction=0.0))
    f = np.array([5.0])
    h = {name: np.abs(modal_transmissibility(rm, f)[:, :, 0]) for name, rm in
         (("empty", reduced_model(empty)), ("rolling", rolling_bed_model(filled)),
          ("locked", reduced_model(locked_bed_design(filled))))}
    share = (h["rolling"] - h["empty"]) / (h["locked"] - h["empty"])
    assert share[0, 0] == pytest.approx(2 / 7, rel=0.03) and share[2, 2] == pytest.approx(1.0, rel=1e-3)


def test_locked_bed_is_the_payload_plus_the_bed(design):
    """The locked-bed design carries the particles as payload: the mass adds up exactly (the
    represented honeycomb's), the fill is 0, and the Z mode drops as the suspended mass grows,
    f0 sqrt(M / (M + m_bed)) (0.5 %: the legs' own mass)."""
    from mgsp_core.particles.bed import bed_from_design, locked_bed_design
    from mgsp_core.structure.modal import reduced_model

    filled = dataclasses.replace(design, particles=dataclasses.replace(design.particles, fill_fraction=0.25,
                                                                       representative_cells=7))
    bed = bed_from_design(filled)
    locked = locked_bed_design(filled)
    assert locked.particles.fill_fraction == 0.0
    assert locked.payload.mass_kg == pytest.approx(design.payload.mass_kg + bed.represented_mass_kg, rel=1e-12)
    m0 = suspended_body(design).mass_kg
    f_z = reduced_model(locked).frequencies_hz
    f0 = reduced_model(design).frequencies_hz[2]
    expect = f0 * np.sqrt(m0 / (m0 + bed.represented_mass_kg))
    assert np.min(np.abs(f_z[:6] - expect)) < 5e-3 * expect

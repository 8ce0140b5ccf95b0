"""Structural model against analytic references and invariants."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import light_legs

from mgsp_core.config import Geometry, LegGroup
from mgsp_core.structure.fem import build_fe_model, leg_sections
from mgsp_core.structure.geometry import (
    closed_form_stiffness,
    dii,
    ideal_stiffness,
    joint_points,
    leg_vectors,
    natural_frequencies_hz,
    suspended_body,
)
from mgsp_core.structure.isotropy import condensed_matrices, solve_design
from mgsp_core.structure.linear import (
    base_motion_system,
    displacement_system,
    frequency_response,
    transmissibility,
)
from mgsp_core.structure.modal import added_mass_transmissibility, modal_transmissibility, reduced_model

G = 9.80665


@pytest.mark.parametrize("seed", range(5))
def test_assembled_ideal_stiffness_equals_closed_form(seed):
    rng = np.random.default_rng(seed)
    groups = tuple(LegGroup(rng.uniform(0.05, 0.15), rng.uniform(0.05, 0.25), rng.uniform(-2, 2),
                            rng.uniform(0, 2), rng.uniform(1e4, 1e6)) for _ in range(2))
    geo = Geometry(height_m=rng.uniform(0.05, 0.15), groups=groups)
    hc = rng.uniform(0.0, 0.1)
    k = ideal_stiffness(geo, np.array([0.0, 0.0, geo.height_m + hc]))
    kc = closed_form_stiffness(geo, hc)
    assert np.max(np.abs(k - kc)) <= 1e-12 * np.max(np.abs(k)), "ideal-joint stiffness vs closed form"


def test_ideal_solve_is_isotropic_and_meets_trace_condition(design):
    solved = solve_design(design, model="ideal")
    k, m, cm = condensed_matrices(solved, "ideal")
    f = natural_frequencies_hz(k, m)
    assert dii(f) <= 1.005, f"ideal DII {dii(f)}"
    w2 = (2 * math.pi * design.design.target_frequency_hz) ** 2
    body = suspended_body(solved)
    k_legs = np.repeat([g.axial_stiffness_n_per_m for g in solved.geometry.groups], 3)
    # trace of the translational block: sum k_i |n_i|^2 = 3 m w^2
    assert k_legs.sum() == pytest.approx(3 * body.mass_kg * w2, rel=1e-4), "sum of axial stiffnesses"
    top, _ = joint_points(solved.geometry)
    n, _ = leg_vectors(solved.geometry)
    rot = np.sum(k_legs * np.sum(np.cross(top - cm, n) ** 2, axis=1))
    assert rot == pytest.approx(w2 * np.trace(body.inertia_kgm2), rel=1e-4), "rotational trace"


def test_default_design_fe_isotropic(reduced, design):
    assert dii(reduced.all_frequencies_hz) <= 1.02
    assert reduced.all_frequencies_hz[:6] == pytest.approx(design.design.target_frequency_hz, rel=0.01)


def test_fe_tends_to_ideal_with_soft_hinges_and_light_legs(design):
    soft = light_legs(design, hinge_diameter_m=0.4e-3)
    soft = dataclasses.replace(soft, leg=dataclasses.replace(soft.leg, bellows=dataclasses.replace(
        soft.leg.bellows, bending_stiffness_nm_per_rad=1e-4, torsional_stiffness_nm_per_rad=1e-4)))
    # the ideal spring of a leg is its elements' axial flexibilities in series
    _, lengths = leg_vectors(soft.geometry)
    groups = []
    for gi, g in enumerate(soft.geometry.groups):
        secs = leg_sections(soft, lengths[3 * gi], g.axial_stiffness_n_per_m)
        k_eff = 1.0 / sum(s.length_m / s.ea_n for s in secs)
        groups.append(dataclasses.replace(g, axial_stiffness_n_per_m=k_eff))
    ideal = dataclasses.replace(soft, geometry=Geometry(soft.geometry.height_m, tuple(groups)))
    k_i, m_i, _ = condensed_matrices(ideal, "ideal")
    f_ideal = natural_frequencies_hz(k_i, m_i)
    f_fe = reduced_model(soft).all_frequencies_hz[:6]
    np.testing.assert_allclose(f_fe, f_ideal, rtol=5e-3, err_msg="FE vs ideal-joint natural frequencies")


def test_matrices_symmetric_and_definite(design):
    fe = build_fe_model(design)
    assert np.array_equal(fe.m, fe.m.T) and np.array_equal(fe.k, fe.k.T)
    assert np.linalg.eigvalsh(fe.m).min() > 0.0, "M positive definite"
    # the free assembly (base included) has exactly six rigid-body modes
    lam = np.linalg.eigvalsh(fe.k)
    scale = lam.max()
    assert np.sum(np.abs(lam) < 1e-9 * scale) == 6, "six zero-stiffness modes of the free assembly"
    kss, _, _, _ = fe.blocks(fe.k)
    assert np.linalg.eigvalsh(kss).min() > 0.0, "K_ss positive definite (base held)"


def test_rigid_map_is_rigid_motion(design):
    """R = -K_ss^-1 K_sb moves the top body as the base moves it: a rigid transformation."""
    fe = build_fe_model(design)
    r = fe.rigid_map()[:6]
    ref = fe.ref_m
    expect = np.eye(6)
    expect[0, 4], expect[0, 3], expect[1, 3] = ref[2], 0.0, -ref[2]
    np.testing.assert_allclose(r, expect, atol=1e-9)


def test_static_sag_under_gravity(design):
    """Light legs: sag = m g / K_z; isotropic: K_z = m w^2, so sag = g / w^2 (1 %: the legs' weight)."""
    light = light_legs(design)
    fe = build_fe_model(light)
    kss, _, _, _ = fe.blocks(fe.k)
    sag = np.linalg.solve(kss, fe.gravity_load(G))[2]
    k_c, _, _ = condensed_matrices(light, "fe")
    m = suspended_body(light).mass_kg
    assert sag == pytest.approx(-m * G / k_c[2, 2], rel=2e-3), "sag vs m g / K_z"
    fe = build_fe_model(design)
    kss, _, _, _ = fe.blocks(fe.k)
    sag = np.linalg.solve(kss, fe.gravity_load(G))[2]
    assert sag == pytest.approx(-G / (2 * math.pi * design.design.target_frequency_hz) ** 2, rel=1e-2)


def test_static_transmissibility_is_one(reduced):
    h = modal_transmissibility(reduced, np.array([1e-4]))[:, :, 0]
    np.testing.assert_allclose(np.diag(h).real, 1.0, atol=1e-7, err_msg="direct static transmissibility")


def test_static_transmissibility_survives_truncation(design):
    rm = reduced_model(dataclasses.replace(design, structure=dataclasses.replace(design.structure, cutoff_hz=40.0)))
    assert rm.n_modes == 6
    h = modal_transmissibility(rm, np.array([1e-4]))[:, :, 0]
    np.testing.assert_allclose(np.diag(h).real, 1.0, atol=1e-7)


def test_high_frequency_roll_off_40_db_per_decade(design):
    rm = reduced_model(light_legs(design))
    f = np.array([300.0, 3000.0])
    h = np.abs(modal_transmissibility(rm, f))
    for i in range(6):
        slope = 20 * np.log10(h[i, i, 1] / h[i, i, 0])
        assert slope == pytest.approx(-40.0, abs=1.0), f"roll-off of DOF {i}: {slope:.2f} dB/decade"


def test_direct_peak_is_one_over_two_zeta(reduced):
    """Z/Z at resonance: the base-excited oscillator's peak 1/(2 zeta) (300 for zeta = 1/600),
    times the Z participation of the suspension modes (they sum to the static 1 less the legs'
    share). The suspension modes lie within 0.011 Hz of each other, a fifth of the half-power
    band f/600, which moves the combined peak by less than 0.5 %."""
    f = np.linspace(29.5, 31.5, 20001)
    peak = np.abs(modal_transmissibility(reduced, f))[2, 2].max()
    suspension = reduced.frequencies_hz < 40.0
    share = float(np.sum(reduced.phi_top[2, suspension] * reduced.participation[suspension, 2]))
    zeta = float(reduced.damping_ratio[0])
    assert peak == pytest.approx(share / (2.0 * zeta), rel=5e-3), f"Z/Z peak {peak}"


def test_added_mass_in_the_modes_is_the_rebuilt_model(design, reduced):
    """A mass added to the top body in the reduced model's own modes: none gives the modal
    sum; a 0.2 kg point mass 5 cm off the axis moves |H| by 0.2-4 % off resonance, and the
    modes reproduce the model rebuilt with it to 2e-4 of |H| (the truncated modes' share)."""
    from mgsp_core.structure.geometry import point_map

    f = np.array([5.0, 10.0, 20.0, 42.0, 55.0, 75.0, 150.0])
    h0 = modal_transmissibility(reduced, f)
    np.testing.assert_allclose(added_mass_transmissibility(reduced, f, np.zeros((6, 6))), h0,
                               rtol=1e-12, atol=1e-15)
    t = point_map(np.array([0.05, 0.02, 0.01]))
    dm = 0.2 * t.T @ t
    exact = np.abs(modal_transmissibility(reduced_model(design, dm), f))
    modes = np.abs(added_mass_transmissibility(reduced, f, dm))
    for i in range(6):
        assert np.abs(np.abs(h0[i, i]) / exact[i, i] - 1).max() > 4e-3
        np.testing.assert_allclose(modes[i, i], exact[i, i], rtol=2e-4, err_msg=f"DOF {i}")


def test_a_lossy_added_mass_damps_the_resonance(reduced):
    """A mass m with a loss factor eta on the payload CM (-j eta m added) adds eta m sum(phi_z^2)
    to the suspension's 2 zeta: the Z/Z peak falls by 2 zeta / (2 zeta + eta m sum(phi_z^2))."""
    f = np.linspace(29.5, 31.5, 4001)
    m, eta = 0.1, 0.2
    dm = np.diag([m, m, m, 0.0, 0.0, 0.0])
    lossless = np.abs(modal_transmissibility(reduced, f))[2, 2].max()
    lossy = np.abs(added_mass_transmissibility(reduced, f, -1j * eta * dm))[2, 2].max()
    suspension = reduced.frequencies_hz < 40.0
    two_zeta = 2.0 * float(reduced.damping_ratio[0])
    added = eta * m * float(np.sum(reduced.phi_top[2, suspension] ** 2))
    assert lossy / lossless == pytest.approx(two_zeta / (two_zeta + added), rel=2e-3)


def test_x_and_y_responses_identical(reduced):
    f = np.geomspace(5, 300, 400)
    h = modal_transmissibility(reduced, f)
    scale = np.abs(h).max()
    # the symmetric mode pairs come out of the eigensolver split by ~1e-8 in frequency
    # (round-off); a lightly damped peak (1/zeta = 600) amplifies that to ~1e-5 of the peak
    assert np.max(np.abs(h[1, 1] - h[0, 0])) < 1e-4 * scale, "Y/Y vs X/X"
    assert np.max(np.abs(h[1, 0] + h[0, 1])) < 1e-4 * scale, "Y/X vs -X/Y"
    assert np.max(np.abs(h[4, 4] - h[3, 3])) < 1e-4 * scale, "ry/ry vs rx/rx"


def test_state_space_equals_modal_sum(reduced):
    f = np.geomspace(1, 2000, 300)
    direct = modal_transmissibility(reduced, f)
    ss = frequency_response(displacement_system(reduced), f)
    via_motion = transmissibility(reduced, f)
    scale = np.abs(direct)
    np.testing.assert_allclose(ss, direct, rtol=0, atol=1e-9 * scale.max())
    np.testing.assert_allclose(via_motion, direct, rtol=0, atol=1e-9 * scale.max())


def test_velocity_and_acceleration_outputs(reduced):
    f = np.array([10.0, 30.0, 120.0])
    jw = 2j * math.pi * f
    d = transmissibility(reduced, f, "displacement")
    for name, k in (("velocity", jw), ("acceleration", jw**2)):
        expect = k * d
        np.testing.assert_allclose(transmissibility(reduced, f, name), expect, rtol=0,
                                   atol=1e-9 * np.abs(expect).max(), err_msg=name)
    assert base_motion_system(reduced).ninputs == 18


# ---------------------------------------------------------------- what the legs endure

def test_static_base_motion_strains_no_leg(reduced):
    """A static rigid base motion moves the structure rigidly: no bellows stroke, no hinge
    bending (to round-off against the response to a unit modal coordinate)."""
    assert np.abs(reduced.stroke_rigid).max() < 1e-9 * np.abs(reduced.stroke_modal).max()
    assert np.abs(reduced.hinge_rigid).max() < 1e-9 * np.abs(reduced.hinge_modal).max()


def test_bellows_carry_the_sag(design):
    """Under gravity, with light legs and soft hinges and bellows bending (ideal joints), the
    bellows' axial forces, k x stroke along each leg, carry the suspended body's weight
    (0.5 %), the same in each group's three legs (three-fold symmetry). (With the design's
    flexures, their bending carries about 2.6 % of it.)"""
    from mgsp_core.structure.fem import leg_maps

    soft = light_legs(design, hinge_diameter_m=0.4e-3)
    design = dataclasses.replace(soft, leg=dataclasses.replace(soft.leg, bellows=dataclasses.replace(
        soft.leg.bellows, bending_stiffness_nm_per_rad=1e-4, torsional_stiffness_nm_per_rad=1e-4)))
    fe = build_fe_model(design)
    kss, _, _, _ = fe.blocks(fe.k)
    x = np.linalg.solve(kss, fe.gravity_load(G))
    maps = leg_maps(fe)
    stroke = maps.stroke_s @ x
    k = np.array([design.geometry.groups[i // 3].axial_stiffness_n_per_m for i in range(6)])
    carried = float(np.sum(k * stroke * fe.leg_axes[:, 2]))
    assert carried == pytest.approx(-suspended_body(design).mass_kg * G, rel=5e-3)
    for g in (slice(0, 3), slice(3, 6)):
        np.testing.assert_allclose(stroke[g], stroke[g][0], rtol=1e-6)
    assert np.all(stroke < 0), "the bellows are compressed"


def test_leg_response_at_low_and_resonant_frequency(reduced):
    """Per unit base displacement the bellows' stroke vanishes towards 0 Hz (rigid following)
    like the payload's relative motion, w^2 / Omega^2, and peaks at the suspension modes."""
    from mgsp_core.structure.modal import leg_transmissibility

    f = np.array([0.01, 0.02, 30.43])
    stroke, hinge = leg_transmissibility(reduced, f)
    z = np.abs(stroke[:, 2, :])
    assert z[:, 1] / z[:, 0] == pytest.approx(np.full(6, 4.0), rel=1e-3)
    assert z[:, 2].min() > 1e3 * z[:, 1].max()
    assert np.abs(hinge[..., 2, 2]).max() > 0


# ---------------------------------------------------------------- deviations

def test_symmetric_design_keeps_z_and_thetaz_out_of_the_other_axes(reduced):
    """The nominal design is three-fold symmetric: Z and thetaZ inputs give no X, Y, thetaX or
    thetaY output, to round-off. Off resonance that is 1e-8 of the direct response; at the
    suspension modes, six within 0.011 Hz, the eigenvectors' round-off is amplified to about
    1e-4 of the direct peak (bound 1e-3; one leg 1 % stiffer gives 0.3, see below)."""
    for f, bound in ((np.array([5.0, 100.0]), 1e-6), (np.arange(29.0, 32.0, 0.002), 1e-3)):
        h = modal_transmissibility(reduced, f)
        for i in (2, 5):
            cross = np.abs(h[[0, 1, 3, 4], i, :]).max()
            assert cross < bound * np.abs(h[i, i, :]).max(), f"input {i}"


def test_deviations_are_drawn_reproducibly_and_couple_the_axes(design):
    """Seed 0 draws nothing; a seed draws the same deviations every time and another seed
    others; one leg 1 % stiffer couples Z into X (the peak X/Z grows from round-off to more
    than 10, the paper's is 98); the isotropic design solve and the summary stay nominal."""
    from mgsp_core.config import Deviations
    from mgsp_core.validation import InputError

    base = Deviations(leg_stiffness_std=0.01, joint_position_std_m=1e-4)
    assert base.drawn() == Deviations()
    one, again, other = (dataclasses.replace(base, seed=s).drawn() for s in (1, 1, 2))
    assert one == again and one != other and one.seed == 0
    stiff = dataclasses.replace(design, deviations=Deviations(leg_stiffness_factors=(1.01, 1, 1, 1, 1, 1)))
    f = np.arange(29.0, 32.0, 0.002)
    h_nom = modal_transmissibility(reduced_model(design), f)
    h = modal_transmissibility(reduced_model(stiff), f)
    assert np.abs(h_nom[0, 2]).max() < 0.1 and np.abs(h[0, 2]).max() > 10
    with pytest.raises(InputError, match="deviations.leg_stiffness_factors"):
        Deviations(leg_stiffness_factors=(1, 1, 1, 1, 1, -1))
    with pytest.raises(InputError, match="deviations.top_joint_offsets_m"):
        Deviations(top_joint_offsets_m=((0, 0),) * 6)


def test_free_base_axis(design, reduced):
    """The paper's thetaX test left the base's Z free. In the symmetric design Z and thetaX do
    not couple, so freeing Z changes nothing (to the round-off at the modes); in a built one
    it does, and the static thetaX transmissibility stays 1 (the base floats rigidly)."""
    from mgsp_core.config import Deviations
    from mgsp_core.structure.linear import free_base_transmissibility, transmissibility

    f = np.array([1e-3, 10.0, 29.0, 30.43, 31.0, 100.0])
    held = transmissibility(reduced, f)[:, 3]
    free = free_base_transmissibility(reduced, f, (2,))[:, 3]
    assert np.abs(free - held).max() < 1e-5 * np.abs(held).max()
    built = dataclasses.replace(design, deviations=Deviations(seed=1, leg_stiffness_std=0.01, cm_offset_std_m=1e-3))
    rm = reduced_model(built)
    free = free_base_transmissibility(rm, f, (2,))[:, 3]
    assert abs(free[3, 0]) == pytest.approx(1.0, abs=1e-6)
    assert np.abs(free - transmissibility(rm, f)[:, 3]).max() > 1.0
    assert np.isnan(free_base_transmissibility(rm, f, (2,))[:, 2]).all()

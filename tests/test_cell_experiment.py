"""The shaken-cell experiment: ledger, containment, determinism, state restore, errors."""

import dataclasses
import json
import math

import numpy as np
import pytest

from mgsp_core.config import Particles
from mgsp_core.particles import honeycomb
from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import PARALLEL_MIN_PARTICLES, bed_from_design, patch_bed
from mgsp_core.particles.cell_experiment import CellExperiment, run_cell_experiment, shake, sideways_mass
from mgsp_core.validation import InputError


def _ledger_residual(res) -> float:
    """(input work - dissipated - change of the particles' energy) / input work [-]."""
    led = res.to_json()["ledger"]
    return (led["input_work_j"] - led["dissipated_normal_j"] - led["dissipated_tangential_j"]
            - led["dissipated_rolling_j"] - led["particle_energy_change_j"]) / led["input_work_j"]


@pytest.mark.parametrize("axis, rolling", [("z", 0.0), ("x", 0.05)])
def test_energy_ledger_closes(design, axis, rolling):
    """At the automatic DEM step the ledger closes to 5e-3 of the input work (measured about
    2.5e-3); its residual is the Verlet trajectory's quadrature error, second order in the
    step: a third of the step closes it at least five times better (ideally nine), within
    1e-3, so the bookkeeping itself is exact in the limit."""
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, rolling_friction=rolling))
    experiment = CellExperiment(fill_fraction=0.5, axis=axis, amplitude_m=1e-3, frequency_hz=30.0,
                                duration_s=0.06)
    res = run_cell_experiment(d, experiment)
    dt = res.settings["time_step_s"]
    fine = run_cell_experiment(dataclasses.replace(d, particles=dataclasses.replace(
        d.particles, time_step_s=dt / 3)), experiment)
    assert abs(_ledger_residual(fine)) < 1e-3
    assert abs(_ledger_residual(fine)) < abs(_ledger_residual(res)) / 5
    j = res.to_json()
    json.dumps(j)
    led = j["ledger"]
    assert led["input_work_j"] > 0 and led["dissipated_normal_j"] > 0
    assert led["dissipated_tangential_j"] > 0
    if rolling:
        assert led["dissipated_rolling_j"] > 0
    assert abs(_ledger_residual(res)) <= 5e-3, f"ledger residual {_ledger_residual(res):.2e}"
    assert j["mean_dissipated_power_w"] > 0 and j["loss_factor"] > 0
    s = j["settings"]
    assert s["particles"] == res.experiment.cells * patch_bed(d, 1, 0.5).particles_per_cell
    assert set(s) == {"cell_size_m", "cell_height_m", "wall_thickness_m", "particle_diameter_m",
                      "particle_density_kg_m3", "youngs_modulus_pa", "poisson_ratio",
                      "restitution", "friction", "time_step_s", "particles"}
    assert set(j["performance"]) == {"particle_steps", "wall_time_s"}


def test_zero_fill_has_no_particles_and_no_cost(design):
    res = run_cell_experiment(design, CellExperiment(fill_fraction=0.0, duration_s=0.01))
    assert res.settings["particles"] == 0 and res.input_work_j == 0.0
    assert res.loss_factor == 0.0 and res.particle_steps == 0


@pytest.mark.parametrize("axis", [2, 0])
def test_no_particle_leaves_its_cell_at_20_g(design, axis):
    bed = patch_bed(design, 1, 0.5, impact_speed_m_s=2.0)
    bed.prime()
    f = 100.0
    amp = 20 * 9.80665 / (2 * math.pi * f) ** 2
    n = int(0.03 / bed.dt)
    acc, _, worst, _ = shake(bed, axis, amp, f, n, check_escape=True)
    r = bed.prm[dk.P_R]
    # the worst centre stays inside every moved wall plane by at least half a radius
    assert worst < -0.5 * r, f"a particle centre came within {-worst} m of leaving"
    assert acc[0] > 0


def test_same_seed_is_bitwise_identical_and_state_restores(design):
    # 32 cells at 90 % fill exceed the parallel threshold: the parallel path is checked
    def run():
        bed = patch_bed(design, 32, 0.9)
        assert bed.n_particles >= PARALLEL_MIN_PARTICLES
        bed.prime()
        acc, _, _, _ = shake(bed, 2, 1e-3, 30.0, 600)
        return bed, acc

    b1, a1 = run()
    b2, a2 = run()
    assert np.array_equal(a1, a2)
    for name in ("x", "v", "w"):
        assert np.array_equal(getattr(b1.arrays, name), getattr(b2.arrays, name))
    # save, run on, restore, run on again: identical
    state = b1.get_state()
    out = np.zeros(6)
    acc = np.zeros(4)
    u = np.array([0, 0, 1e-4, 1e-6, -2e-6, 0.0])
    ud = np.array([0, 0, 0.01, 1e-4, 0, 0.0])
    udd = np.array([0, 0, -20.0, 0, 0, 0.0])  # beyond lift-off: the cells stay awake
    for _ in range(300):
        b1.step(np.array([0.01, 0.0, 0.0]), u, ud, udd, out, acc)
    x_end, out_end, acc_end = b1.arrays.x.copy(), out.copy(), acc.copy()
    b1.set_state(state)
    acc = np.zeros(4)
    for _ in range(300):
        b1.step(np.array([0.01, 0.0, 0.0]), u, ud, udd, out, acc)
    assert np.array_equal(b1.arrays.x, x_end)
    assert np.array_equal(out, out_end) and np.array_equal(acc, acc_end)


def test_another_seed_arranges_the_same_particles(design):
    """A fill fraction gives one particle count whatever the seed (a column's count varies
    with its packing: seeds 0 and 1 settle columns of different counts at 93 % fill); the
    seed changes where the particles lie."""
    beds = [patch_bed(dataclasses.replace(design, particles=dataclasses.replace(design.particles, seed=s)),
                      1, 0.93) for s in (0, 1, 2)]
    counts = [b.particles_per_cell for b in beds]
    assert counts[0] > 0 and counts[1:] == counts[:1] * 2, counts
    assert not np.array_equal(beds[0].arrays.x, beds[1].arrays.x), "seed 1 arranges them as seed 0"


def test_wrench_at_rest_is_the_particle_weight_and_moment_about_p_ref(design):
    bed = bed_from_design(design, fill=0.25)
    out = bed.prime(np.zeros(3))
    w_total = bed.represented_mass_kg * design.structure.gravity_m_s2
    # settled beds nearly in equilibrium: the walls carry the weight
    assert out[2] == pytest.approx(-w_total, rel=0.02)
    # moment about a shifted reference point changes by r x F
    p = np.array([0.05, -0.02, 0.0])
    out2 = bed.prime(p)
    assert np.array_equal(out2[:3], out[:3])
    m_expected = out[3:] - np.cross(p, out[:3])
    assert np.allclose(out2[3:], m_expected, rtol=1e-9, atol=1e-12)


def test_sideways_a_monolayer_rolls_and_a_jammed_bed_is_carried_whole(design):
    """Free spheres rolling without slip on a floor accelerating at a feel a friction force
    (2/7) m a (I = 2/5 m r^2, no rolling resistance): a monolayer (25 % fill, the bed one
    diameter deep) shaken sideways at 0.02 g carries 2/7 of its mass, and dissipates
    next to nothing. A jammed bed (93 % fill) at the same level sleeps and is carried whole."""
    g = design.structure.gravity_m_s2
    loose = patch_bed(design, 3, fill=0.25)
    assert loose.bed_height_m == pytest.approx(design.particles.diameter_m, rel=1e-3) and not loose.jammed
    loose.prime()
    m, eta = sideways_mass(loose, 0.02 * g, 60.0, cycles=6.0)
    assert m == pytest.approx(2.0 / 7.0, rel=0.01) and abs(eta) < 0.01, f"m_eff / m {m}, loss factor {eta}"
    jammed = patch_bed(design, 1, fill=0.93)
    jammed.prime()
    m, eta = sideways_mass(jammed, 0.02 * g, 20.0, cycles=6.0)
    assert jammed.jammed and jammed.arrays.sleep.all()
    assert m == pytest.approx(1.0, abs=2e-3) and abs(eta) < 2e-3, f"m_eff / m {m}, loss factor {eta}"
    with pytest.raises(InputError, match="level_m_s2"):
        sideways_mass(jammed, 0.0, 20.0)


def test_representative_bed_particle_load_matches_full_honeycomb(design):
    bed = bed_from_design(design, fill=0.5)
    layout = honeycomb.honeycomb_layout(design.top_platform, design.geometry)
    n = bed.particles_per_cell
    mp = bed.particle_mass_kg
    x = bed.arrays.x
    rep_mass, rep_first, rep_inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    for c in range(bed.n_cells):
        m, f1, i2 = honeycomb.load_moments(bed.cell_centres_m[c:c + 1], bed.weights[c:c + 1],
                                           x[c * n:(c + 1) * n], mp)
        rep_mass += m
        rep_first += f1
        rep_inertia += i2
    full = honeycomb.load_moments(layout.centres_m, np.ones(layout.n_cells), x[:n], mp)
    assert rep_mass == pytest.approx(full[0], rel=5e-3)
    assert np.max(np.abs(rep_first - full[1])) <= 5e-3 * full[0] * design.top_platform.radius_m
    assert np.max(np.abs(rep_inertia - full[2])) <= 5e-3 * np.max(np.abs(full[2]))


def test_bad_input_is_named(design):
    with pytest.raises(InputError, match="particles.fill_fraction"):
        Particles(fill_fraction=0.96)
    big = dataclasses.replace(design, particles=dataclasses.replace(design.particles,
                                                                    diameter_m=0.0095))
    with pytest.raises(InputError, match="particles.diameter_m"):
        patch_bed(big, 1, 0.5)
    with pytest.raises(InputError, match="axis"):
        CellExperiment(fill_fraction=0.5, axis="y")
    with pytest.raises(InputError, match="frequency_hz"):
        CellExperiment(fill_fraction=0.5, frequency_hz=-1.0)

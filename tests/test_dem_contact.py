"""Analytic checks of the DEM contact laws: restitution, Hertz time, energy, Coulomb limit."""

import dataclasses
import math

import numpy as np
import pytest
from numba import njit

from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import (choose_time_step, contact_parameters, damping_beta,
                                     hertz_time, rebound_ratio)
from mgsp_core.particles import honeycomb
from mgsp_core.config import Particles
from mgsp_core.validation import InputError

APO = 0.0047371  # inner apothem of the default cell [m]
H = 0.010  # core height [m]


def make_bed(pos, vel, particles, dt, g=0.0):
    """A single closed cell holding the given particles (cell frame), forces primed."""
    prm = contact_parameters(particles, APO, H, dt, g)
    bed = dk.allocate_bed(np.array([len(pos)]))
    bed.x[:] = pos
    bed.v[:] = vel
    geom = dk.Geom(np.zeros((1, 3)), honeycomb.wall_normals(np.zeros(1)), np.ones(1))
    out = np.zeros(6)
    dk.dem_prime(bed, geom, prm, np.zeros(3), np.zeros(6), np.zeros(6), out)
    return bed, geom, prm


@njit(cache=True)
def _contacts(bed, prm, flags):
    """Mark the active contacts (pairs and walls) in flags (N, N+8); returns their count."""
    x = bed.x
    planes = bed.planes
    n = x.shape[0]
    r = prm[dk.P_R]
    cnt = 0
    for i in range(n):
        for j in range(n + 8):
            flags[i, j] = False
        for j in range(i + 1, n):
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            if dx * dx + dy * dy + dz * dz < 4 * r * r:
                flags[i, j] = True
                cnt += 1
        for k in range(8):
            gap = planes[0, k, 3] - (planes[0, k, 0] * x[i, 0] + planes[0, k, 1] * x[i, 1]
                                     + planes[0, k, 2] * x[i, 2])
            if gap < r:
                flags[i, n + k] = True
                cnt += 1
    return cnt


@njit(cache=True)
def _run_counting(bed, geom, prm, nsteps, target):
    """Step until `target` contact onsets (or nsteps); returns (onsets, steps)."""
    n = bed.x.shape[0]
    old = np.zeros((n, n + 8), dtype=np.bool_)
    new = np.zeros((n, n + 8), dtype=np.bool_)
    z = np.zeros(6)
    out = np.zeros(6)
    acc = np.zeros(4)
    _contacts(bed, prm, old)
    onsets = 0
    for s in range(nsteps):
        dk.dem_step(bed, geom, prm, np.zeros(3), z, z, out, acc)
        _contacts(bed, prm, new)
        for i in range(n):
            for j in range(n + 8):
                if new[i, j] and not old[i, j]:
                    onsets += 1
                old[i, j] = new[i, j]
        if onsets >= target:
            return onsets, s + 1
    return onsets, nsteps


def collide(bed, geom, prm, max_steps=200000):
    """Step through one collision; returns (v before, w before, v after, w after, steps in contact)."""
    z = np.zeros(6)
    out = np.zeros(6)
    acc = np.zeros(4)
    flags = np.zeros((bed.x.shape[0], bed.x.shape[0] + 8), dtype=np.bool_)
    before = None
    steps = 0
    for _ in range(max_steps):
        v0 = bed.v.copy()
        w0 = bed.w.copy()
        dk.dem_step(bed, geom, prm, np.zeros(3), z, z, out, acc)
        c = _contacts(bed, prm, flags)
        if c and before is None:
            before = (v0, w0)
        if c:
            steps += 1
        if before is not None and c == 0:
            return before[0], before[1], bed.v.copy(), bed.w.copy(), steps
    raise AssertionError("no complete collision")


@pytest.mark.parametrize("e", [0.3, 0.6, 0.9])
def test_drop_on_floor_rebounds_with_restitution(e):
    p = Particles(wall_restitution=e, wall_friction=0.0, friction=0.0)
    r = 0.5 * p.diameter_m
    bed, geom, prm = make_bed(np.array([[0.0, 0.0, -0.5 * H + r + 2e-4]]),
                              np.array([[0.0, 0.0, -0.5]]), p, 2e-7, g=9.80665)
    vb, _, va, _, _ = collide(bed, geom, prm)
    ratio = -va[0, 2] / vb[0, 2]
    assert ratio == pytest.approx(e, rel=0.01), f"floor rebound velocity ratio {ratio} vs e = {e}"


@pytest.mark.parametrize("e", [0.3, 0.6, 0.9])
def test_head_on_collision_rebounds_with_restitution(e):
    p = Particles(restitution=e, friction=0.0, wall_friction=0.0)
    r = 0.5 * p.diameter_m
    pos = np.array([[-r - 1e-4, 0.0, 0.0], [r + 1e-4, 0.0, 0.0]])
    vel = np.array([[0.4, 0.0, 0.0], [-0.4, 0.0, 0.0]])
    bed, geom, prm = make_bed(pos, vel, p, 2e-7)
    vb, _, va, _, _ = collide(bed, geom, prm)
    ratio = -(va[1, 0] - va[0, 0]) / (vb[1, 0] - vb[0, 0])
    assert ratio == pytest.approx(e, rel=0.01), f"head-on velocity ratio {ratio} vs e = {e}"


def test_contact_duration_is_hertz_time_for_elastic_impact():
    p = Particles(restitution=1.0, friction=0.0, wall_friction=0.0)
    r = 0.5 * p.diameter_m
    v = 0.5
    dt = 5e-9
    pos = np.array([[-r - 2e-6, 0.0, 0.0], [r + 2e-6, 0.0, 0.0]])
    bed, geom, prm = make_bed(pos, np.array([[v, 0, 0], [-v, 0, 0]]), p, dt)
    _, _, _, _, steps = collide(bed, geom, prm, max_steps=100000)
    m = prm[dk.P_M]
    ystar = p.youngs_modulus_pa / (2 * (1 - p.poisson_ratio ** 2))
    t_h = hertz_time(0.5 * m, 0.5 * r, ystar, 2 * v)
    assert steps * dt == pytest.approx(t_h, rel=0.02), f"contact time {steps * dt} vs Hertz {t_h}"


def test_elastic_frictionless_energy_conserved_over_1000_collisions():
    p = Particles(restitution=1.0, wall_restitution=1.0, friction=0.0, wall_friction=0.0)
    rng = np.random.default_rng(3)
    pos = np.array([[-2.2e-3, 0, -2e-3], [2.2e-3, 0, -2e-3], [0, 2.2e-3, 0.5e-3],
                    [0, -2.2e-3, 0.5e-3], [0, 0, 3e-3], [0, 0, -2.5e-3],
                    [-2.2e-3, 0, 2e-3], [2.2e-3, 0, 2e-3]])
    vel = rng.uniform(-1.5, 1.5, (8, 3))
    bed, geom, prm = make_bed(pos, vel, p, 2e-7, g=9.80665)
    en = np.zeros(5)
    dk.bed_energy(bed, geom, prm, en)
    e0 = en.sum()
    onsets, steps = _run_counting(bed, geom, prm, 20_000_000, 1000)
    assert onsets >= 1000, f"only {onsets} collisions in {steps} steps"
    dk.bed_energy(bed, geom, prm, en)
    assert abs(en.sum() - e0) / e0 < 1e-4, f"energy drift {(en.sum() - e0) / e0:.3e} relative"


@pytest.mark.parametrize("vt, sliding", [(2.0, True), (0.05, False)])
def test_oblique_impact_obeys_coulomb_limit(vt, sliding):
    mu = 0.3
    p = Particles(wall_restitution=0.6, wall_friction=mu)
    r = 0.5 * p.diameter_m
    bed, geom, prm = make_bed(np.array([[0.0, 0.0, -0.5 * H + r + 1e-5]]),
                              np.array([[vt, 0.0, -0.5]]), p, 2e-8)
    vb, _, va, _, _ = collide(bed, geom, prm)
    jn = va[0, 2] - vb[0, 2]  # per unit mass
    jt = abs(va[0, 0] - vb[0, 0])
    assert jn > 0
    assert jt <= mu * jn * (1 + 1e-9), f"tangential impulse {jt} > mu x normal {mu * jn}"
    if sliding:
        assert jt >= 0.97 * mu * jn, f"grazing impact should slide: {jt} vs {mu * jn}"
    else:
        assert 0.0 < jt < 0.8 * mu * jn, f"near-normal impact should stick: {jt} vs {mu * jn}"


def test_restitution_calibration_accounts_for_the_clip():
    # the uncalibrated LIGGGHTS beta gives a higher rebound once the force is clipped at zero
    e = 0.3
    b_naive = math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)
    assert dem.rebound_ratio(b_naive) > 1.2 * e
    assert dem.rebound_ratio(dem.damping_beta(e)) == pytest.approx(e, rel=1e-9)


def test_time_step_rule():
    p = Particles()
    ts = dem.choose_time_step(p, 1.0)
    assert ts.time_step_s == pytest.approx(0.1 * min(ts.rayleigh_s, ts.hertz_s))
    assert 0.9e-6 < ts.time_step_s < 1.2e-6
    assert dem.choose_time_step(dataclasses.replace(p, time_step_s=5e-7)).time_step_s == 5e-7
    with pytest.raises(InputError, match="particles.time_step_s"):
        dem.choose_time_step(dataclasses.replace(p, time_step_s=1e-4))

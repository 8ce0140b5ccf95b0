"""Analytic checks of the DEM contact laws: restitution, Hertz time, energy, Coulomb limit."""

import dataclasses
import math

import numba
import numpy as np
import pytest
from numba import njit

from mgsp_core.config import Particles
from mgsp_core.particles import honeycomb
from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import (
    choose_time_step,
    contact_parameters,
    damping_beta,
    hertz_time,
    rebound_ratio,
)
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
        dk.dem_step(bed, geom, prm, np.zeros(3), z, z, z, out, acc)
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
        dk.dem_step(bed, geom, prm, np.zeros(3), z, z, z, out, acc)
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


def _closed_form_beta(e):
    return math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)


@pytest.mark.parametrize("e", [0.3, 0.6, 0.9])
def test_unclipped_contact_rebounds_with_the_closed_form_beta(e):
    # m* d'' + GN d^(1/4) d' + KH d^(3/2) = 0, the force allowed to turn attractive, with the
    # pair coefficients of contact_parameters and the damping of the closed-form beta (GN is
    # proportional to -beta), integrated here: the rebound velocity ratio is e
    from scipy.integrate import solve_ivp

    prm = contact_parameters(Particles(restitution=e), APO, H, 1e-7, 0.0)
    m_star = 0.5 * prm[dk.P_M]
    kh = prm[dk.P_KH_PP]
    gn = prm[dk.P_GN_PP] * _closed_form_beta(e) / damping_beta(e)
    v0 = 1.0

    def rhs(t, y):
        d, dd = max(y[0], 0.0), y[1]
        return [dd, -(kh * d ** 1.5 + gn * d ** 0.25 * dd) / m_star]

    def separated(t, y):
        return y[0] if t > 0.0 else 1.0

    separated.terminal = True
    separated.direction = -1
    t_h = 2.87 * (m_star ** 2 / ((0.75 * kh) ** 2 * v0)) ** 0.2  # Hertz time, KH = 4/3 Y* sqrt(R*)
    sol = solve_ivp(rhs, [0.0, 10 * t_h], [0.0, v0], method="DOP853", events=separated,
                    rtol=1e-12, atol=[1e-18, 1e-13], max_step=t_h / 2000)
    ratio = -sol.y_events[0][0][1] / v0
    assert ratio == pytest.approx(e, rel=1e-8), f"unclipped rebound ratio {ratio} vs e = {e}"


@pytest.mark.parametrize("e", [0.3, 0.6, 0.9])
def test_restitution_calibration_accounts_for_the_clip(e):
    # the closed-form beta rebounds higher once the force is clipped at zero (by 32 % at
    # e = 0.3, 0.2 % at e = 0.9) ...
    assert rebound_ratio(_closed_form_beta(e)) > 1.002 * e
    # ... the calibrated beta gives e, measured on a head-on collision through the DEM
    # kernel: its error in the ratio is first order in the step (about -0.5 dt / t_H at
    # e = 0.3, less at larger e), so e must be met within dt / t_H, at two steps
    p = Particles(restitution=e, friction=0.0, wall_friction=0.0)
    r = 0.5 * p.diameter_m
    v = 0.5
    m = p.density_kg_m3 * 4.0 / 3.0 * math.pi * r ** 3
    ystar = p.youngs_modulus_pa / (2 * (1 - p.poisson_ratio ** 2))
    t_h = hertz_time(0.5 * m, 0.5 * r, ystar, 2 * v)
    for n in (100, 1000):
        dt = t_h / n
        pos = np.array([[-r - 0.3 * v * dt, 0.0, 0.0], [r + 0.3 * v * dt, 0.0, 0.0]])
        bed, geom, prm = make_bed(pos, np.array([[v, 0, 0], [-v, 0, 0]]), p, dt)
        vb, _, va, _, _ = collide(bed, geom, prm)
        ratio = -(va[1, 0] - va[0, 0]) / (vb[1, 0] - vb[0, 0])
        assert abs(ratio / e - 1.0) <= dt / t_h, f"dt = t_H/{n}: rebound ratio {ratio} vs e = {e}"


def test_time_step_rule():
    # steel balls of 2 mm: r = 1e-3 m, E = 2e9 Pa, nu = 0.3, rho = 7800 kg/m^3, by hand:
    # Rayleigh: G = E / (2 (1 + nu)) = 2e9 / 2.6 = 7.692308e8 Pa,
    #   sqrt(rho / G) = sqrt(1.014e-5) = 3.184337e-3 s/m,
    #   dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766) = 1.000389e-5 / 0.92553 = 1.080882e-5 s
    # Hertz (two equal spheres): m = rho 4/3 pi r^3 = 3.267256e-5 kg, m* = m/2 = 1.633628e-5 kg,
    #   R* = r/2 = 5e-4 m, Y* = E / (2 (1 - nu^2)) = 2e9 / 1.82 = 1.098901e9 Pa,
    #   m*^2 / (R* Y*^2 v) = 2.668741e-10 / (5e-4 x 1.207584e18 x v) = 4.419969e-25 / v [s^5],
    #   t_H = 2.87 (4.419969e-25 / v)^(1/5) = 2.87 x 1.346120e-5 = 3.863365e-5 s at v = 1 m/s,
    #   3.863365e-5 / 1000^(1/5) = 3.863365e-5 / 3.981072 = 9.704334e-6 s at v = 1000 m/s
    p = Particles(diameter_m=0.002, density_kg_m3=7800.0, youngs_modulus_pa=2e9, poisson_ratio=0.3)
    ts = choose_time_step(p, 1.0)
    assert ts.rayleigh_s == pytest.approx(1.080882e-5, rel=1e-6)
    assert ts.hertz_s == pytest.approx(3.863365e-5, rel=1e-6)
    assert ts.time_step_s == pytest.approx(3.242646e-6, rel=1e-6)  # 0.3 dt_R, the shorter
    fast = choose_time_step(p, 1000.0)
    assert fast.hertz_s == pytest.approx(9.704334e-6, rel=1e-6)
    assert fast.time_step_s == pytest.approx(2.911300e-6, rel=1e-6)  # 0.3 t_H, now the shorter
    assert choose_time_step(dataclasses.replace(p, time_step_s=5e-7)).time_step_s == 5e-7
    with pytest.raises(InputError, match="particles.time_step_s"):
        choose_time_step(dataclasses.replace(p, time_step_s=1e-4))


def test_cells_step_in_parallel_when_the_layer_gives_them_threads():
    """The kernel steps a bed's cells in parallel when prm[P_THREADS] says more than one
    thread and there is more than one cell; the layer decides (below)."""
    bed = dk.allocate_bed(np.full(2, 10))
    prm = np.zeros(dk.N_PRM)
    prm[dk.P_THREADS] = 1
    assert not dk._parallel(bed, prm)
    prm[dk.P_THREADS] = 2
    assert dk._parallel(bed, prm)
    assert not dk._parallel(dk.allocate_bed([2000]), prm)  # one cell


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_a_bed_stepped_without_timing_uses_threads_from_the_threshold(design):
    """build_bed gives a bed the caller's threads from PARALLEL_MIN_PARTICLES particles on, a
    smaller one a single thread (no coupled simulator times it)."""
    from mgsp_core.particles.bed import PARALLEL_MIN_PARTICLES, patch_bed

    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        small = patch_bed(design, 4, 0.25)
        big = patch_bed(design, 19, 0.93)  # the FMU's default bed
    finally:
        numba.set_num_threads(before)
    assert small.prm[dk.P_THREADS] == 1 and not dk._parallel(small.arrays, small.prm)
    assert small.n_particles > 0 and big.n_particles >= PARALLEL_MIN_PARTICLES and big.prm[dk.P_THREADS] == 2
    assert dk._parallel(big.arrays, big.prm)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_each_dem_kernel_compiles_once(design):
    """Beds stepped serially and in parallel, primed, shaken and their energy summed call
    one specialisation of each DEM kernel (run-time flags, signed cell indices): a second
    would compile again in every first run. Read from numba's on-disk index of each kernel
    (a kernel loaded from the cache inside its caller has no signatures in the process)."""
    from numba.core.registry import CPUDispatcher

    from mgsp_core.particles.bed import patch_bed
    from mgsp_core.particles.cell_experiment import CellExperiment, run_cell_experiment

    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        beds = [patch_bed(design, 4, 0.25), patch_bed(design, 19, 0.93)]
    finally:
        numba.set_num_threads(before)
    assert [dk._parallel(b.arrays, b.prm) for b in beds] == [False, True]
    for b in beds:
        b.prime()
        b.step(np.zeros(3), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(4))
        b.energy()
    for cells in (1, 19):
        run_cell_experiment(design, CellExperiment(fill_fraction=0.93, cells=cells, axis="z", amplitude_m=1e-4,
                                                   frequency_hz=30.0, duration_s=2e-4))
    compiled = {name: {key[0] for key in f._cache._cache_file._load_index()}
                for name, f in vars(dk).items() if isinstance(f, CPUDispatcher)}
    assert len(compiled["_cell_step"]) >= 1, "the kernels are cached"
    twice = {name: sorted(map(str, sigs)) for name, sigs in compiled.items() if len(sigs) > 1}
    assert not twice, f"kernels compiled more than once: {twice}"


def test_bed_records_the_callers_thread_count(design):
    from mgsp_core.particles.bed import contact_parameters

    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        prm = contact_parameters(design.particles, 4e-3, 1e-2, 1e-6, 9.81)
        assert prm[dk.P_THREADS] == 1
    finally:
        numba.set_num_threads(before)


def test_wall_velocity_is_the_time_derivative_of_the_wall_position():
    """A cell 0.1 m from the reference point, the platform turning 0.08 rad about x and y and
    translating: a wall material point p moves as x = p + dc + t x p (the walls' linearised
    rigid motion, dc = kernels._cell_displacement); its central difference in time equals the
    walls' velocity the contacts use, vc + o x p(x) with p recovered from x
    (kernels._material), to the difference's own error; the displaced point as lever arm,
    vc + o x x, is off by about |o| |dc| (8 % of the wall speed here)."""
    geom = dk.Geom(cell_pos=np.array([[0.1, 0.03, 0.02]]), wall_n=np.zeros((1, 6, 3)), weights=np.ones(1))
    p_ref = np.array([0.0, 0.0, -0.05])
    w = 2 * math.pi * 30.0
    amp = np.array([1e-3, -2e-3, 5e-4, 0.08, -0.05, 0.02])

    def u(t):
        return amp * np.sin(w * t + np.arange(6))

    def ud(t):
        return amp * w * np.cos(w * t + np.arange(6))

    p = np.array([2.0e-3, -1.5e-3, 4.0e-3])  # a wall point in the cell frame [m]

    def position(t):
        dc = np.array(dk._cell_displacement(0, geom, p_ref, u(t)))
        return p + dc + np.cross(u(t)[3:], p), dc

    t, h = 0.0123, 1e-7
    x, dc = position(t)
    fd = (position(t + h)[0] - position(t - h)[0]) / (2 * h)
    v = ud(t)
    o = v[3:]
    vc = v[:3] + np.cross(o, geom.cell_pos[0] - p_ref)
    lever = np.array(dk._material(*x, *dc, *u(t)[3:]))
    np.testing.assert_allclose(lever, p, rtol=0, atol=1e-15)
    speed = np.linalg.norm(fd)
    np.testing.assert_allclose(vc + np.cross(o, lever), fd, rtol=0, atol=1e-7 * speed)
    assert np.linalg.norm(vc + np.cross(o, x) - fd) > 0.02 * speed, "the old lever arm is not consistent"


def test_largest_overlap_is_the_hertz_maximum_for_an_elastic_impact():
    """Two spheres meeting head-on elastically at 2 x 0.5 m/s: the bed records the largest
    overlap over the radius, Hertz's (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) / R (1 %)."""
    p = Particles(restitution=1.0, friction=0.0, wall_friction=0.0)
    r = 0.5 * p.diameter_m
    v = 0.5
    pos = np.array([[-r - 2e-6, 0.0, 0.0], [r + 2e-6, 0.0, 0.0]])
    bed, geom, prm = make_bed(pos, np.array([[v, 0, 0], [-v, 0, 0]]), p, 5e-9)
    collide(bed, geom, prm, max_steps=100000)
    m = prm[dk.P_M]
    ystar = p.youngs_modulus_pa / (2 * (1 - p.poisson_ratio ** 2))
    delta = (15 * (0.5 * m) * (2 * v) ** 2 / (16 * ystar * math.sqrt(0.5 * r))) ** 0.4
    assert bed.overlap[0] == pytest.approx(delta / r, rel=1e-2)


@pytest.mark.parametrize("v", [0.01, 0.3, 1.0, 5.0])
def test_automatic_time_step_resolves_impacts_up_to_5_m_s(v):
    """At the automatic DEM step of the default particles (choose_time_step), a head-on
    pair impact and an oblique (45 deg) wall impact at v [m/s] rebound with the design's
    restitution within 0.5 dt / t_H(v) (the calibrated contact's error is first order in the
    step and depends on where in a step the contact starts; 2 % at 1 m/s, 3.5 % at 5 m/s),
    and the wall impact's tangential velocity ratio (sliding and rolling) is within 1 % of
    that at a step 20 times finer: the step resolves the contacts it has to, from a slow
    settle to 5 m/s (a bed shaken at several g)."""
    p = Particles()
    r = 0.5 * p.diameter_m
    dt = choose_time_step(p).time_step_s

    def impacts(step):
        gap = 2 * v * step
        bed, geom, prm = make_bed(np.array([[-r - gap, 0.0, 0.0], [r + gap, 0.0, 0.0]]),
                                  np.array([[v / 2, 0, 0], [-v / 2, 0, 0]]), p, step)
        vb, _, va, _, _ = collide(bed, geom, prm, max_steps=10 ** 7)
        e_pair = -(va[1, 0] - va[0, 0]) / (vb[1, 0] - vb[0, 0])
        s = v / math.sqrt(2.0)
        bed, geom, prm = make_bed(np.array([[0.0, 0.0, -0.5 * H + r + v * step]]), np.array([[s, 0.0, -s]]),
                                  p, step)
        vb, _, va, _, _ = collide(bed, geom, prm, max_steps=10 ** 7)
        return e_pair, -va[0, 2] / vb[0, 2], va[0, 0] / vb[0, 0]

    e_pair, e_wall, tangential = impacts(dt)
    r_, m = 0.5 * p.diameter_m, p.density_kg_m3 * 4.0 / 3.0 * math.pi * (0.5 * p.diameter_m) ** 3
    ystar = p.youngs_modulus_pa / (2 * (1 - p.poisson_ratio ** 2))
    bound = 0.5 * dt / hertz_time(0.5 * m, 0.5 * r_, ystar, v)
    assert e_pair == pytest.approx(p.restitution, rel=bound)
    assert e_wall == pytest.approx(p.wall_restitution, rel=bound)
    assert tangential == pytest.approx(impacts(dt / 20)[2], rel=0.01)

"""The particle bed: design dataclasses -> DEM arrays, time step, state, energy ledger.

The thin layer over :mod:`mgsp_core.particles.kernels`.  Typical use::

    bed = bed_from_design(design)               # representative cells of the honeycomb
    bed.prime(p_ref)                            # forces at the initial state
    kernels.dem_step(*bed.step_args(p_ref), u, ud, udd, out, acc)   # or bed.step(...)

Contact coefficients (see ``docs/particles.md``): Hertz normal force
``F_el = (4/3) Y* sqrt(R*) d^1.5`` with restitution damping ``-gamma_n v_n``,
``gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*)``, ``S_n = 2 Y* sqrt(R* d)``, the total normal
force clipped at zero.  Because of the clip, ``beta`` is not ``ln e / sqrt(ln^2 e + pi^2)``
of the requested restitution e (that value gives e only when the force may turn
attractive near separation); :func:`damping_beta` calibrates beta so that the rebound
velocity ratio of the clipped model equals e.  Walls are of the particle material.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from mgsp_core import cache
from mgsp_core.config import Design, Particles, TopPlatform
from mgsp_core.particles import honeycomb, packing
from mgsp_core.particles import kernels as dk
from mgsp_core.validation import InputError

__all__ = ["damping_beta", "rebound_ratio", "TimeStep", "choose_time_step", "contact_parameters",
           "ParticleBed", "build_bed", "bed_from_design", "carried_design", "patch_bed", "rolling_bed_model",
           "rolling_limit", "ROLLING_SHARE", "SETTLE_RESTITUTION",
           "MAX_DISTINCT_PACKINGS", "PARALLEL_MIN_PARTICLES"]

#: restitution used while settling a bed (dissipative, to come to rest quickly)
SETTLE_RESTITUTION = 0.2
#: at most this many independent packings; further cells reuse them cyclically
MAX_DISTINCT_PACKINGS = 64
#: default safety factor on min(Rayleigh time, Hertz time) [-]. Chosen over a decade and more
#: (0.0125-0.5, docs/studies/dem-time-step.md): shaken beds dissipate the same within their
#: seed scatter at 0.3 as at 0.0125; restitution at 1-5 m/s impacts is met within 0.5 dt / t_H
#: (2-3.5 %); the energy ledger closes to about 3e-3 (second order in the step). 0.3 costs a
#: third of the earlier 0.1.
TIME_STEP_SAFETY = 0.3
#: default largest impact speed for the Hertz time when nothing better is known [m/s]
DEFAULT_IMPACT_SPEED = 1.0
#: a bed stepped without timing (a cell experiment, a benchmark: no coupled simulator to
#: choose, mgsp_core.coupled.threads) is stepped on the caller's numba threads only from this
#: many particles, else on one: a parallel region per DEM step costs ~10 us, and far more on
#: shared cores. Measured through the FMU at its defaults in the fifth session (2 quiet cores,
#: docs/studies/speed-levers.md): at 1463 particles two threads took 0.79 of one's wall time,
#: at 1064 0.99
PARALLEL_MIN_PARTICLES = 1400
#: particles moving with their walls to within this speed are quiet (may sleep) [m/s]
SLEEP_SPEED_M_S = 1e-3
#: sideways wall accelerations below this fraction of g count as none for sleeping [-]: under
#: a vertical input the representative cells' residual asymmetry tilts the platform a little
#: (about 1e-4 g sideways at the cells at 0.15 g vertical), and rolling spheres move < 10 um
#: at 5 Hz and this level
SLEEP_ROLL_FLOOR = 1e-3
#: a cell's walls must stay below the sleep limits this long before it may sleep [s] (longer
#: than a half period above 10 Hz, so that a sine whose peaks cross a limit keeps it awake)
SLEEP_CALM_S = 0.05
#: share of a sphere's mass a monolayer (:attr:`ParticleBed.monolayer`) carries along its
#: walls' x, y and z motion while its spheres roll without slip on the floor and stay on it: a
#: uniform sphere (I = 2/5 m r^2) on a floor accelerating at a feels a friction force 2/7 m a.
#: Measured on shaken 7-cell patches at 25 % fill: 0.274-0.286 at 0.005-0.3 g (20 and 60 Hz)
#: and to 0.8 g at 100 Hz; at 20 Hz 0.266 at 0.5 g and 0.260 at 0.8 g, the loss factor 0.10
#: and 0.28 (the spheres travel further and strike each other) (tests/test_cell_experiment.py;
#: docs/studies/speed-levers.md, twenty-first session)
ROLLING_SHARE = (2.0 / 7.0, 2.0 / 7.0, 1.0)


def rebound_ratio(beta: float) -> float:
    """Rebound velocity ratio of the clipped damped Hertz contact for damping ``beta``.

    Dimensionless (m* = 1, k_H = 1, impact speed 1; the ratio depends on beta only).
    """
    from scipy.integrate import solve_ivp

    cg = 2.0 * math.sqrt(5.0 / 6.0) * (-beta) * math.sqrt(1.5)

    def rhs(t, y):
        d, dd = y
        if d <= 0.0:
            return [dd, 0.0]
        fn = d * math.sqrt(d) + cg * d ** 0.25 * dd
        return [dd, -max(fn, 0.0)]

    def out(t, y):
        return y[0] if t > 1e-6 else 1.0

    out.terminal = True
    out.direction = -1
    sol = solve_ivp(rhs, [0.0, 50.0], [0.0, 1.0], events=out, rtol=1e-11, atol=1e-14,
                    max_step=0.005)
    return float(-sol.y_events[0][0][1])


@functools.lru_cache(maxsize=64)
def damping_beta(restitution: float) -> float:
    """The damping ``beta`` (< 0) for which the clipped Hertz contact rebounds with ratio e.

    The calibration takes seconds (a root search over ODE solves), so its result is kept on
    disk beside the packings, exactly (a hexadecimal float), per restitution and package
    content; an unwritable cache only means calibrating again."""
    e = float(restitution)
    if not 0.0 < e <= 1.0:
        raise InputError(f"restitution = {e!r}: must lie in (0, 1]")
    if e == 1.0:
        return 0.0
    path = cache.root() / "restitution" / f"beta-{_package_digest()}-{e.hex()}.txt"
    try:
        return float.fromhex(path.read_text().strip())
    except (OSError, ValueError):
        pass
    beta = _calibrate_beta(e)
    cache.store(path, lambda tmp: tmp.write_text(beta.hex()))
    return beta


def _calibrate_beta(e: float) -> float:
    """Root search of :func:`damping_beta` for a restitution 0 < e < 1."""
    from scipy.optimize import brentq

    b0 = math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)
    lo = b0
    while rebound_ratio(lo) > e:
        lo = -1.0 + 0.5 * (1.0 + lo) if lo > -0.999 else lo * 1.5
        if lo < -50:
            raise InputError(f"restitution = {e!r}: too small for the clipped Hertz model")
    return brentq(lambda b: rebound_ratio(b) - e, lo, 0.0, xtol=1e-13, rtol=1e-13)


def _effective(p: Particles):
    r = 0.5 * p.diameter_m
    m = p.density_kg_m3 * 4.0 / 3.0 * math.pi * r ** 3
    ystar = p.youngs_modulus_pa / (2.0 * (1.0 - p.poisson_ratio ** 2))
    gstar = p.youngs_modulus_pa / (4.0 * (2.0 - p.poisson_ratio) * (1.0 + p.poisson_ratio))
    return r, m, ystar, gstar


@dataclass(frozen=True)
class TimeStep:
    """The DEM time step and the times it comes from [s]."""

    time_step_s: float
    rayleigh_s: float
    hertz_s: float
    impact_speed_m_s: float
    safety: float
    overridden: bool


def hertz_time(m_star: float, r_star: float, y_star: float, speed: float) -> float:
    """Hertz contact duration 2.87 (m*^2 / (R* Y*^2 v))^(1/5) [s]."""
    return 2.87 * (m_star ** 2 / (r_star * y_star ** 2 * speed)) ** 0.2


def choose_time_step(p: Particles, impact_speed_m_s: float = DEFAULT_IMPACT_SPEED,
                     safety: float = TIME_STEP_SAFETY) -> TimeStep:
    """``safety * min(Rayleigh time, Hertz time at impact_speed)``, or ``p.time_step_s`` if set."""
    r, m, ystar, _ = _effective(p)
    g = p.youngs_modulus_pa / (2.0 * (1.0 + p.poisson_ratio))
    t_r = math.pi * r * math.sqrt(p.density_kg_m3 / g) / (0.1631 * p.poisson_ratio + 0.8766)
    v = max(impact_speed_m_s, 1e-3)
    t_h = hertz_time(0.5 * m, 0.5 * r, ystar, v)
    if p.time_step_s > 0.0:
        dt = p.time_step_s
        if dt > 0.5 * min(t_r, t_h):
            raise InputError(f"particles.time_step_s = {dt!r}: must be <= half the shorter of "
                              f"the Rayleigh time {t_r:.3g} s and the Hertz time {t_h:.3g} s")
        return TimeStep(dt, t_r, t_h, v, dt / min(t_r, t_h), True)
    return TimeStep(safety * min(t_r, t_h), t_r, t_h, v, safety, False)


def sleep_limits(p: Particles, gravity_m_s2: float, jammed: bool) -> tuple[float, float]:
    """(downward, sideways) wall accelerations [m/s^2] below which a quiet cell of these
    particles may sleep: ``p.sleep_fraction`` of what lifts the bed off its floor (g) and of
    what moves it sideways. A bed that can roll moves sideways under any acceleration unless
    rolling resistance holds it (min(friction, wall friction, rolling friction) g, at least
    SLEEP_ROLL_FLOOR g); a jammed bed (:attr:`ParticleBed.jammed`: no particle can rise over
    another) cannot roll and has to slide (min(friction, wall friction) g). Zeros where
    ``p.sleep_fraction`` is 0 (never)."""
    if jammed:
        resist = min(p.friction, p.wall_friction)
    else:
        resist = max(min(p.friction, p.wall_friction, p.rolling_friction), SLEEP_ROLL_FLOOR)
    return p.sleep_fraction * gravity_m_s2, p.sleep_fraction * resist * gravity_m_s2


def rolling_limit(p: Particles, gravity_m_s2: float) -> float:
    """Sideways wall acceleration [m/s^2] below which a monolayer's spheres roll without slip:
    ``p.sleep_fraction`` of where the floor's friction, 2/7 m a (:data:`ROLLING_SHARE`), reaches
    ``p.wall_friction`` m g (a = 3.5 mu g: 1.05 g at mu = 0.3; at 1.2 g the shaken patches'
    share left 2/7, 0.279 at 100 Hz and 0.52 at 20 Hz). 0 where ``p.sleep_fraction`` is 0."""
    return p.sleep_fraction * p.wall_friction * gravity_m_s2 / ROLLING_SHARE[0]


def contact_parameters(p: Particles, inner_apothem_m: float, cell_height_m: float,
                       time_step_s: float, gravity_m_s2: float, skin_m: float | None = None,
                       restitution: float | None = None,
                       wall_restitution: float | None = None) -> np.ndarray:
    """The kernel parameter vector (N_PRM,) for these particles and cell, with the caller's
    numba thread count (which decides whether big beds are stepped in parallel).

    Sleeping (``p.sleep_fraction`` > 0): a quiet cell sleeps while its walls accelerate less
    than the limits of :func:`sleep_limits` for a bed that can roll (:func:`build_bed` raises
    the sideways one where the settled bed is jammed). See :mod:`mgsp_core.particles.kernels`."""
    r, m, ystar, gstar = _effective(p)
    prm = np.zeros(dk.N_PRM)
    prm[dk.P_R] = r
    prm[dk.P_M] = m
    prm[dk.P_I] = 0.4 * m * r * r
    prm[dk.P_DT] = time_step_s
    prm[dk.P_G] = gravity_m_s2
    prm[dk.P_APO] = inner_apothem_m
    prm[dk.P_HH] = 0.5 * cell_height_m
    prm[dk.P_SKIN] = 0.1 * p.diameter_m if skin_m is None else skin_m
    c56 = 2.0 * math.sqrt(5.0 / 6.0)
    for base, rs, ms, e, mu in (
        (dk.P_KH_PP, 0.5 * r, 0.5 * m, p.restitution if restitution is None else restitution,
         p.friction),
        (dk.P_KH_PW, r, m, p.wall_restitution if wall_restitution is None else wall_restitution,
         p.wall_friction),
    ):
        beta = damping_beta(e)
        prm[base + 0] = 4.0 / 3.0 * ystar * math.sqrt(rs)
        prm[base + 1] = c56 * (-beta) * math.sqrt(2.0 * ystar * math.sqrt(rs) * ms)
        prm[base + 2] = 8.0 * gstar * math.sqrt(rs)
        prm[base + 3] = c56 * (-beta) * math.sqrt(8.0 * gstar * math.sqrt(rs) * ms)
        prm[base + 4] = mu
        prm[base + 5] = p.rolling_friction * rs
    prm[dk.P_THREADS] = numba.get_num_threads()
    if p.sleep_fraction > 0.0:
        prm[dk.P_SLEEP_AV], prm[dk.P_SLEEP_AH] = sleep_limits(p, gravity_m_s2, jammed=False)
        prm[dk.P_SLEEP_V] = SLEEP_SPEED_M_S
        prm[dk.P_SLEEP_N] = math.ceil(SLEEP_CALM_S / time_step_s) if time_step_s > 0 else 0.0
    return prm


def _check_fits(p: Particles, inner_apothem_m: float, cell_height_m: float) -> None:
    if p.diameter_m >= 2.0 * inner_apothem_m:
        raise InputError(f"particles.diameter_m = {p.diameter_m!r}: must be < the cell's inner "
                          f"width across flats {2 * inner_apothem_m:g} m")
    if p.diameter_m >= cell_height_m:
        raise InputError(f"particles.diameter_m = {p.diameter_m!r}: must be < the core height "
                          f"{cell_height_m:g} m")


_PACK_CACHE: dict = {}


@functools.lru_cache(maxsize=1)
def _package_digest() -> str:
    """The digest of this process's mgsp_core sources, read once (:func:`mgsp_core.cache.source_digest`)."""
    return cache.source_digest(Path(__file__).resolve().parents[1])


def _pack_cache_file(key: tuple) -> Path:
    """Where a settled packing is kept on disk: ``<cache root>/packings/<hash>.npz``, the hash over
    the parameters and the package's sources (a changed source makes a new file)."""
    h = hashlib.sha256(repr(key).encode())
    h.update(_package_digest().encode())
    return cache.root() / "packings" / f"{h.hexdigest()[:24]}.npz"


def _packings(p: Particles, prm: np.ndarray, wall_n: np.ndarray, cell_height_m: float,
              fill: float, n_packings: int, per_cell: int | None, settle_dt: float):
    """(count per cell, SettledBeds), cached in-process and on disk per parameters (the cached
    arrays are the computed ones, bit for bit)."""
    sp2 = contact_parameters(dataclasses.replace(p, sleep_fraction=0.0), prm[dk.P_APO], cell_height_m,
                             settle_dt, prm[dk.P_G], restitution=SETTLE_RESTITUTION,
                             wall_restitution=SETTLE_RESTITUTION)
    keyed = sp2.copy()
    keyed[dk.P_THREADS] = 0.0  # not part of the key: the packings do not depend on it
    key = (keyed.tobytes(), wall_n.tobytes(), cell_height_m, fill, n_packings, per_cell, p.seed)
    if key in _PACK_CACHE:
        return _PACK_CACHE[key]
    path = _pack_cache_file(key)
    try:
        with np.load(path, allow_pickle=False) as z:
            found = (int(z["n"]), packing.SettledBeds(z["positions_m"].copy(), z["bed_height_m"].copy(),
                                                       z["solid_fraction"].copy(), float(z["settle_time_s"])))
    except (OSError, KeyError, ValueError):
        n = per_cell if per_cell is not None else packing.fill_count(sp2, wall_n, fill, cell_height_m)
        beds = packing.settle(sp2, wall_n, n, n_packings if n else 1, cell_height_m, p.seed)
        found = (n, beds)
        cache.store(path, lambda tmp: np.savez(tmp, n=n, positions_m=beds.positions_m,
                                               bed_height_m=beds.bed_height_m,
                                               solid_fraction=beds.solid_fraction,
                                               settle_time_s=beds.settle_time_s))
    _PACK_CACHE[key] = found
    return found


class ParticleBed:
    """The particles of the simulated cells: structure-of-arrays state plus geometry.

    Attributes
    ----------
    arrays : mgsp_core.particles.kernels.Bed
        The kernels' state and scratch arrays (fields ``BED_FIELDS``).
    geom : mgsp_core.particles.kernels.Geom
        ``cell_pos`` (C,3) [m], ``wall_n`` (C,6,3), ``weights`` (C,).
    prm : ndarray (N_PRM,)
        Kernel parameters.
    cell_centres_m : ndarray (C,2)
        Simulated cells' centres in the platform frame [m].
    spread_inertia_kgm2 : ndarray (3,3)
        Inertia of the represented particles that the simulated cells leave out [kg m^2]:
        zeros, but for one cell standing for all (:func:`bed_from_design`,
        :func:`mgsp_core.particles.honeycomb.spread_inertia`), which
        :func:`carried_design` hands to the structure.
    """

    def __init__(self, arrays, geom, prm, cell_centres_m, particles_per_cell, bed_height_m,
                 solid_fraction, fill_fraction, time_step: TimeStep, frame_origin_m,
                 cell_height_m, wall_thickness_m, cell_size_m, settle_time_s=0.0):
        self.arrays = arrays
        self.geom = geom
        self.prm = prm
        self.cell_centres_m = cell_centres_m
        self.particles_per_cell = int(particles_per_cell)
        self.bed_height_m = float(bed_height_m)
        self.solid_fraction = float(solid_fraction)
        self.fill_fraction = float(fill_fraction)
        self.time_step = time_step
        self.frame_origin_m = np.asarray(frame_origin_m, dtype=float)
        self.cell_height_m = cell_height_m
        self.wall_thickness_m = wall_thickness_m
        self.cell_size_m = cell_size_m
        self.settle_time_s = settle_time_s
        self.spread_inertia_kgm2 = np.zeros((3, 3))

    # --- sizes -----------------------------------------------------------------------
    @property
    def n_cells(self) -> int:
        return int(self.geom.weights.shape[0])

    @property
    def n_particles(self) -> int:
        return int(self.arrays.x.shape[0])

    @property
    def weights(self) -> np.ndarray:
        return self.geom.weights

    @property
    def dt(self) -> float:
        return float(self.prm[dk.P_DT])

    @property
    def headroom_m(self) -> float:
        """Inner cell height left above the settled bed's highest particle (the packings'
        mean) [m]: below one particle diameter no particle can rise over another, and the bed
        is jammed between floor and ceiling."""
        return self.cell_height_m - self.bed_height_m

    @property
    def jammed(self) -> bool:
        """Whether the settled bed leaves less than one particle diameter above it
        (:attr:`headroom_m`): no particle can rise over another, so the bed cannot roll and
        moves as a block until it lifts off or slides (False without particles)."""
        return self.n_particles > 0 and self.headroom_m < 2.0 * self.prm[dk.P_R]

    @property
    def monolayer(self) -> bool:
        """Whether every sphere of the settled bed rests on the floor: its top lies less than
        1.5 diameters above it (a sphere resting on others lies 1.8 or more), so that shaken
        sideways below :func:`rolling_limit` its spheres roll (False without particles)."""
        return self.n_particles > 0 and self.bed_height_m < 3.0 * self.prm[dk.P_R]

    def mass_matrix(self, ref_m, share=(1.0, 1.0, 1.0)) -> np.ndarray:
        """6x6 mass matrix [kg, kg m, kg m^2] of the represented particles as point masses for
        small motions of the reference point `ref_m` (3,) [m] (global coordinates), each
        carrying `share` (3,) of its mass along x, y and z (:data:`ROLLING_SHARE` for a rolling
        monolayer; the spheres' own rotary inertia left out)."""
        from mgsp_core.structure.geometry import point_map

        w, x = self._point_masses()
        d = np.asarray(share, dtype=float)[:, None]
        m = np.zeros((6, 6))
        for wi, xi in zip(w, x):
            t = point_map(xi - np.asarray(ref_m, dtype=float))
            m += wi * t.T @ (d * t)
        return m

    @property
    def particle_mass_kg(self) -> float:
        return float(self.prm[dk.P_M])

    @property
    def represented_mass_kg(self) -> float:
        """Particle mass of the honeycomb the bed stands for (weights applied) [kg]."""
        counts = np.diff(self.arrays.cell_start)
        return float(np.dot(self.weights, counts) * self.prm[dk.P_M])

    def rigid_body(self):
        """The represented particle load as one rigid body at rest (weights applied): mass
        [kg], CM (3,) [m] and inertia about it (3, 3) [kg m^2], global coordinates (each
        particle a point mass plus its own rotary inertia)."""
        from mgsp_core.structure.geometry import RigidBody

        w, x = self._point_masses()
        mass = float(w.sum())
        cm = (w[:, None] * x).sum(axis=0) / mass
        r = x - cm
        inertia = (np.eye(3) * (w * (r * r).sum(axis=1)).sum() - (w[:, None] * r).T @ r
                   + np.eye(3) * self.prm[dk.P_I] * np.dot(self.weights, np.diff(self.arrays.cell_start)))
        return RigidBody(mass, cm, inertia)

    def _point_masses(self) -> tuple[np.ndarray, np.ndarray]:
        """Each particle's represented mass (N,) [kg] (its cell's weight applied) and global
        position (N, 3) [m]."""
        counts = np.diff(self.arrays.cell_start)
        return (np.repeat(self.weights, counts) * self.prm[dk.P_M],
                np.repeat(self.geom.cell_pos, counts, axis=0) + self.arrays.x)

    # --- stepping ----------------------------------------------------------------------
    def step_args(self, p_ref_m):
        """``(bed, geom, prm, p_ref)``: the first four arguments of ``dem_step``."""
        return self.arrays, self.geom, self.prm, np.asarray(p_ref_m, dtype=float)

    def prime(self, p_ref_m=(0.0, 0.0, 0.0), u=None, ud=None) -> np.ndarray:
        """Evaluate forces at the current state (call once before the first step)."""
        u = np.zeros(6) if u is None else np.asarray(u, dtype=float)
        ud = np.zeros(6) if ud is None else np.asarray(ud, dtype=float)
        out = np.zeros(6)
        dk.dem_prime(self.arrays, self.geom, self.prm, np.asarray(p_ref_m, dtype=float), u, ud, out)
        return out

    def step(self, p_ref_m, u, ud, udd, out, acc) -> None:
        """One DEM step (python-level call of :func:`mgsp_core.particles.kernels.dem_step`)."""
        dk.dem_step(self.arrays, self.geom, self.prm, np.asarray(p_ref_m, dtype=float),
                    u, ud, udd, out, acc)

    def check_status(self) -> None:
        st = self.arrays.status
        if st.any():
            raise RuntimeError(f"DEM neighbour list overflow in cells {np.nonzero(st)[0].tolist()}")

    # --- energy and state ----------------------------------------------------------------
    def energy(self) -> dict:
        """Weighted particle energies [J]: kinetic, rotational, potential, normal and
        tangential elastic, and their sum ``total``."""
        out = np.zeros(5)
        dk.bed_energy(self.arrays, self.geom, self.prm, out)
        names = ("kinetic_j", "rotational_j", "potential_j", "normal_elastic_j",
                 "tangential_elastic_j")
        d = {k: float(v) for k, v in zip(names, out)}
        d["total_j"] = float(out.sum())
        return d

    def kinetic_energy(self) -> float:
        """Weighted translational plus rotational kinetic energy of the particles [J]: the
        ``kinetic_j + rotational_j`` of :meth:`energy`, bitwise, without its contact sums."""
        return dk.bed_kinetic_energy(self.arrays, self.geom, self.prm)

    def get_state(self) -> dict:
        """Copies of every state array (positions, velocities, angular velocities, forces,
        neighbour lists and contact histories); restoring it continues bitwise."""
        return {name: getattr(self.arrays, name).copy() for name in dk.STATE_FIELDS}

    def set_state(self, state: dict) -> None:
        """Copy a state from :meth:`get_state` back into the bed's arrays (in place)."""
        for name in dk.STATE_FIELDS:
            dst = getattr(self.arrays, name)
            src = np.asarray(state[name])
            if src.shape != dst.shape or src.dtype != dst.dtype:
                raise ValueError(f"state[{name!r}]: shape {src.shape} {src.dtype}, expected "
                                 f"{dst.shape} {dst.dtype}")
            np.copyto(dst, src)


def build_bed(p: Particles, top: TopPlatform, centres_m: np.ndarray, weights: np.ndarray,
              orientation_rad: np.ndarray, frame_origin_m, gravity_m_s2: float,
              impact_speed_m_s: float = DEFAULT_IMPACT_SPEED,
              per_cell: int | None = None) -> ParticleBed:
    """A bed in the given cells, filled to ``p.fill_fraction`` with settled packings.

    ``per_cell`` fixes the particle count per cell instead (benchmarks); every cell then
    holds that many particles whatever the fill fraction.
    """
    apo = honeycomb.inner_apothem_m(top)
    h = top.core_height_m
    _check_fits(p, apo, h)
    ts = choose_time_step(p, impact_speed_m_s)
    prm = contact_parameters(p, apo, h, ts.time_step_s, gravity_m_s2)
    ncell = len(centres_m)
    wall_n = honeycomb.wall_normals(orientation_rad)
    npk = min(ncell, MAX_DISTINCT_PACKINGS)
    if p.fill_fraction == 0.0 and per_cell is None:
        n, beds = 0, None
    else:
        if np.ptp(np.asarray(orientation_rad)) != 0.0:
            raise ValueError("cells of different orientations are not supported")
        n, beds = _packings(p, prm, wall_n[0], h, p.fill_fraction, npk, per_cell,
                            0.25 * min(ts.rayleigh_s, ts.hertz_s))
    arrays = dk.allocate_bed(np.full(ncell, n))
    if ncell * n < PARALLEL_MIN_PARTICLES:
        prm[dk.P_THREADS] = 1.0
    if n:
        for c in range(ncell):
            arrays.x[c * n:(c + 1) * n] = beds.positions_m[c % len(beds.positions_m)]
    origin = np.asarray(frame_origin_m, dtype=float)
    cell_pos = np.zeros((ncell, 3))
    cell_pos[:, 0:2] = np.asarray(centres_m)[:, 0:2]
    cell_pos += origin
    geom = dk.Geom(cell_pos, wall_n, np.asarray(weights, dtype=float).copy())
    bed = ParticleBed(
        arrays, geom, prm, np.asarray(centres_m, dtype=float).copy(), n,
        float(np.mean(beds.bed_height_m)) if n else 0.0,
        float(np.mean(beds.solid_fraction)) if n else 0.0,
        p.fill_fraction, ts, origin, h, top.foil_thickness_m, top.cell_size_m,
        beds.settle_time_s if n else 0.0)
    if bed.jammed and p.sleep_fraction > 0.0:
        prm[dk.P_SLEEP_AH] = sleep_limits(p, gravity_m_s2, jammed=True)[1]
    return bed


def bed_from_design(design: Design, fill: float | None = None,
                    representative: int | None = None, frame_origin_m=None,
                    impact_speed_m_s: float = DEFAULT_IMPACT_SPEED) -> ParticleBed:
    """The particle bed of a design's top platform.

    Parameters
    ----------
    design : Design
    fill : float, optional
        Fill fraction; defaults to ``design.particles.fill_fraction``.
    representative : int, optional
        Number of representative cells (0: every cell); defaults to
        ``design.particles.representative_cells``.
    frame_origin_m : (3,), optional
        Global position of the platform frame origin (the top platform centre) [m];
        defaults to ``(0, 0, design.geometry.height_m)``.
    """
    p = design.particles
    if fill is not None:
        p = dataclasses.replace(p, fill_fraction=fill)
    k = p.representative_cells if representative is None else representative
    layout = honeycomb.honeycomb_layout(design.top_platform, design.geometry)
    idx, w = honeycomb.representative_cells(layout, k)
    origin = (0.0, 0.0, design.geometry.height_m) if frame_origin_m is None else frame_origin_m
    bed = build_bed(p, design.top_platform, layout.centres_m[idx], w,
                    layout.orientation_rad[idx], origin, design.structure.gravity_m_s2,
                    impact_speed_m_s)
    if idx.size == 1:  # one cell for all: the cells' spread about it is left out
        bed.spread_inertia_kgm2 = honeycomb.spread_inertia(layout.centres_m, layout.centres_m[idx[0]],
                                                           bed.represented_mass_kg / layout.n_cells)
    return bed


def carried_design(design: Design, bed: ParticleBed) -> Design:
    """The design whose payload carries, rigidly, the inertia its bed's representative cells
    leave out (:attr:`ParticleBed.spread_inertia_kgm2`): the structure the coupled simulator
    adds the bed to. The design itself where nothing is left out."""
    extra = bed.spread_inertia_kgm2
    if not extra.any():
        return design
    p = design.payload
    return dataclasses.replace(design, payload=dataclasses.replace(
        p, inertia_kgm2=tuple(map(tuple, np.array(p.inertia_kgm2) + extra))))


def locked_bed_design(design: Design) -> Design:
    """The design with its particle bed locked: the settled particles of its fill, rigidly
    fixed to the top platform, added to the payload (mass, CM height, inertia about the new
    CM) and the fill set to 0, so that the structural model and the linear reference give the
    bed-as-added-mass regime exactly (the design's deviations still apply on top). The bed's
    CM lies off the axis by the packings' scatter (0.36 mm at 25 % fill with every cell,
    0.1 mm or less above), which the payload's axisymmetric CM leaves out."""
    from mgsp_core.structure.geometry import RigidBody

    bed = bed_from_design(design)
    p = carried_design(design, bed).payload
    nominal = RigidBody(p.mass_kg, np.array([0.0, 0.0, design.geometry.height_m + p.cm_height_m]),
                        np.array(p.inertia_kgm2))
    total = nominal + bed.rigid_body()
    payload = dataclasses.replace(p, mass_kg=total.mass_kg, inertia_kgm2=tuple(map(tuple, total.inertia_kgm2)),
                                  cm_height_m=float(total.cm_m[2] - design.geometry.height_m))
    return dataclasses.replace(design, payload=payload,
                               particles=dataclasses.replace(design.particles, fill_fraction=0.0))


def rolling_bed_model(design: Design):
    """The reduced model of the design with its bed as a rolling monolayer: the settled
    particles of its fill (its representative cells, :func:`bed_from_design`) added to the top
    body of its structure (:func:`carried_design`, the fill set to 0) as point masses carrying
    :data:`ROLLING_SHARE` of their mass (all of it vertically, 2/7 sideways), the regime of a
    monolayer below lift-off and :func:`rolling_limit`. Measured against the DEM at X 25 % fill
    (14 cells, 1e-4 m): the off-resonance steps 5-23 and 42-300 Hz within 0.39 %, where the
    locked bed lay up to 5.7 % off (docs/studies/speed-levers.md, twenty-first session)."""
    from mgsp_core.structure.geometry import payload_cm
    from mgsp_core.structure.modal import reduced_model

    bed = bed_from_design(design)
    empty = carried_design(design, bed)
    empty = dataclasses.replace(empty, particles=dataclasses.replace(empty.particles, fill_fraction=0.0))
    return reduced_model(empty, bed.mass_matrix(payload_cm(empty), ROLLING_SHARE))


def patch_bed(design: Design, n_cells: int, fill: float | None = None,
              impact_speed_m_s: float = DEFAULT_IMPACT_SPEED,
              per_cell: int | None = None) -> ParticleBed:
    """A compact patch of ``n_cells`` cells of the design's honeycomb (weights 1), the
    platform frame origin at the global origin."""
    p = design.particles
    if fill is not None:
        p = dataclasses.replace(p, fill_fraction=fill)
    top = design.top_platform
    centres = honeycomb.patch_cells(n_cells, top.cell_size_m)
    return build_bed(p, top, centres, np.ones(len(centres)), np.zeros(len(centres)),
                     (0.0, 0.0, 0.0), design.structure.gravity_m_s2, impact_speed_m_s,
                     per_cell)

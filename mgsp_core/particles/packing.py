"""Seeded particle beds settled under gravity in a hexagonal cell.

Deterministic: the same parameters and seed give bitwise the same bed.  Particles start
on a jittered triangular lattice (spacing 1.1 d) stacked in a column above the floor,
fall under gravity and come to rest by the DEM itself (:mod:`mgsp_core.particles.kernels`,
with a dissipative settling restitution supplied by the caller); the column may be
taller than the cell (the ceiling is raised while settling).  Positions are returned in
the cell frame: origin at the cell centre, z = 0 at the core mid-plane, floor at -h/2.

The particle count for a fill fraction phi (filled height / cell height) is found once
per design: a generous column is settled and every particle whose top lies above the
fill line ``-h/2 + phi h`` is removed; the count left is the count of every cell. The
column is settled with :data:`COUNT_SEED` whatever the seed of the beds, so that beds of
different seeds at one fill fraction hold the same particles, arranged differently (a
column's count varies with its packing: at 93 % fill, 2e9 Pa, seeds 0 and 1 gave 77 and 74
particles per cell, and the peak moved by 2.8 %, docs/studies/speed-levers.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mgsp_core.particles import honeycomb
from mgsp_core.particles import kernels as dk

__all__ = ["COUNT_SEED", "SettledBeds", "lattice_column", "settle", "fill_count"]

#: seed of the column that turns a fill fraction into a particle count (module text)
COUNT_SEED = 0


@dataclass(frozen=True)
class SettledBeds:
    """Settled packings: positions (n_packings, n, 3) in the cell frame [m]."""

    positions_m: np.ndarray
    #: top of the highest particle above the floor, per packing [m]
    bed_height_m: np.ndarray
    #: particle volume / (inner cross-section x bed height), per packing [-]
    solid_fraction: np.ndarray
    settle_time_s: float


def lattice_column(n: int, radius_m: float, apothem_m: float, floor_z_m: float,
                   rng: np.random.Generator) -> np.ndarray:
    """n start positions (n, 3): layers of a jittered triangular lattice inside the hexagon."""
    d = 2.0 * radius_m
    a = 1.1 * d
    jit = 0.04 * d
    clear = apothem_m - radius_m - jit - 0.02 * d
    if clear < 0.0:
        raise ValueError("particle does not fit in the cell")
    m = int(math.ceil(2 * apothem_m / a)) + 2
    pts = []
    for i in range(-m, m + 1):
        for j in range(-m, m + 1):
            p = np.array([a * (i + 0.5 * j), a * j * math.sqrt(3.0) / 2.0])
            ok = True
            for k in range(6):
                ang = k * math.pi / 3.0
                if p[0] * math.cos(ang) + p[1] * math.sin(ang) > clear:
                    ok = False
                    break
            if ok:
                pts.append(p)
    layer = np.array(pts).reshape(-1, 2)
    if len(layer) == 0:
        layer = np.zeros((1, 2))
    out = np.zeros((n, 3))
    for q in range(n):
        lay, k = divmod(q, len(layer))
        out[q, 0:2] = layer[k] + rng.uniform(-jit, jit, 2)
        out[q, 2] = floor_z_m + radius_m + 0.05 * d + lay * a + rng.uniform(0.0, jit)
    return out


def _settle_arrays(prm: np.ndarray, start: np.ndarray, wall_n: np.ndarray, max_time_s: float,
                   rest_speed_m_s: float):
    """Settle the packings ``start`` (P, n, 3) (cell frame of a cell with half height
    prm[P_HH]); returns the settled positions and the simulated time."""
    npk, n, _ = start.shape
    bed = dk.allocate_bed(np.full(npk, n))
    bed.x[:] = start.reshape(-1, 3)
    spacing = 1.0  # cells far apart in the global frame (they never interact anyway)
    cell_pos = np.zeros((npk, 3))
    cell_pos[:, 0] = spacing * np.arange(npk)
    geom = dk.Geom(cell_pos, np.repeat(wall_n[None], npk, axis=0), np.ones(npk))
    p_ref = np.zeros(3)
    zero6 = np.zeros(6)
    out = np.zeros(6)
    acc = np.zeros(4)
    dk.dem_prime(bed, geom, prm, p_ref, zero6, zero6, out)
    dt = prm[dk.P_DT]
    chunk = max(1, int(round(0.005 / dt)))
    hist = np.zeros((0, 10))
    t = 0.0
    ke_rest = 0.5 * prm[dk.P_M] * rest_speed_m_s ** 2 * npk * n
    en = np.zeros(5)
    while t < max_time_s:
        dk.shake_run(bed, geom, prm, p_ref, 2, 0.0, 0.0, t, chunk, 0, acc, out, hist, False)
        t += chunk * dt
        dk.bed_energy(bed, geom, prm, en)
        if t > 0.03 and en[0] + en[1] < ke_rest:
            break
    return bed.x.reshape(npk, n, 3).copy(), t


def settle(prm: np.ndarray, wall_n: np.ndarray, n: int, n_packings: int, cell_height_m: float,
           seed: int, max_time_s: float = 0.6, rest_speed_m_s: float = 2e-3) -> SettledBeds:
    """Settle ``n_packings`` independent beds of ``n`` particles each.

    Parameters
    ----------
    prm : ndarray, (N_PRM,)
        Contact parameters for settling (the caller chooses a dissipative restitution);
        ``prm[P_HH]`` is ignored and replaced by a column tall enough for the start.
    wall_n : ndarray, (6, 3)
        Outward wall normals of the cell.
    n, n_packings : int
        Particles per bed, number of independent beds (packing p uses seed (seed, p)).
    cell_height_m : float
        Inner height of the real cell [m]; the returned z are in its frame.
    """
    r = prm[dk.P_R]
    apo = prm[dk.P_APO]
    hh = 0.5 * cell_height_m
    floor = -hh
    starts = np.zeros((n_packings, n, 3))
    for p in range(n_packings):
        rng = np.random.default_rng([int(seed), p])
        starts[p] = lattice_column(n, r, apo, floor, rng)
    top = float(starts[:, :, 2].max()) + 2.0 * r if n else hh
    hh_s = max(hh, 0.5 * (top - floor) + r)
    shift = hh_s - hh  # settle frame z = real z - shift (floors coincide)
    prm_s = prm.copy()
    prm_s[dk.P_HH] = hh_s
    if n == 0:
        pos = starts
        t = 0.0
    else:
        pos, t = _settle_arrays(prm_s, starts - np.array([0.0, 0.0, shift]), wall_n,
                                max_time_s, rest_speed_m_s)
        pos[:, :, 2] += shift
    height = (pos[:, :, 2].max(axis=1) + r - floor) if n else np.zeros(n_packings)
    area = honeycomb.hexagon_area_m2(apo)
    vol = n * 4.0 / 3.0 * math.pi * r ** 3
    sf = np.where(height > 0, vol / (area * np.maximum(height, 1e-300)), 0.0)
    return SettledBeds(pos, height, sf, t)


def fill_count(prm: np.ndarray, wall_n: np.ndarray, fill: float, cell_height_m: float) -> int:
    """Particles per cell for fill fraction ``fill`` (filled height / cell height).

    A column of about 1.3 times the expected count is settled from :data:`COUNT_SEED`; the
    particles whose top is above the fill line are counted out.
    """
    if fill <= 0.0:
        return 0
    r = prm[dk.P_R]
    apo = prm[dk.P_APO]
    area = honeycomb.hexagon_area_m2(apo)
    vp = 4.0 / 3.0 * math.pi * r ** 3
    guess = int(math.ceil(1.3 * 0.6 * area * fill * cell_height_m / vp)) + 12
    beds = settle(prm, wall_n, guess, 1, cell_height_m, COUNT_SEED)
    z = beds.positions_m[0, :, 2]
    line = -0.5 * cell_height_m + fill * cell_height_m
    kept = int(np.count_nonzero(z + r <= line))
    if kept == guess:  # the column did not reach the line: settle a taller one
        beds = settle(prm, wall_n, 2 * guess, 1, cell_height_m, COUNT_SEED)
        kept = int(np.count_nonzero(beds.positions_m[0, :, 2] + r <= line))
    return kept

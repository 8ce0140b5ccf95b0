"""Honeycomb cell layout of the top platform and the representative cells that stand for it.

The core is a regular hexagonal honeycomb: cell size ``s`` across flats (centre spacing),
foil gauge ``t`` (one wall), core height ``h``.  One cell is centred on the platform
centre; every cell has the same orientation, given by the angle of its first wall normal
from the platform x axis (the six outward wall normals are at ``orientation + k 60 deg``).
The inner clearance of a cell, centre to wall face, is ``(s - t) / 2``; the double foil
of the ribbon walls is ignored for it (a 0.025 mm difference, documented in
``docs/particles.md``).  Cells cut by the platform rim or by a leg-joint insert (a disc of
``insert_diameter_m`` around each top joint) hold no particles and are excluded.

Representative cells: ``K`` cells chosen by a deterministic k-means partition of the
cells (each cluster's most central cell), with weights (initially the cluster sizes)
corrected so that the weighted count and the weighted first and second moments of the
cell centres equal the full honeycomb's.  With identical particle load in every cell this
makes the mass, the first moments and the inertia tensor about the platform centre equal
to those of the full load (to rounding), for every ``K >= 7``.  ``K = 1`` is the centre
cell standing for every cell (weight: their number): the count and, on a layout centred on
that cell, the first moments match; the cells' spread about the centre does not
(:func:`spread_inertia`), and :func:`mgsp_core.particles.bed.carried_design` carries it
rigidly.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from mgsp_core.config import Geometry, TopPlatform, check_cell_count
from mgsp_core.structure.geometry import joint_points
from mgsp_core.validation import check_integer

__all__ = ["HoneycombLayout", "honeycomb_layout", "inner_apothem_m", "hexagon_area_m2", "wall_normals",
           "representative_cells", "spread_inertia", "load_moments", "patch_cells"]


def inner_apothem_m(top: TopPlatform) -> float:
    """Centre of a cell to the inner face of its wall, (s - t) / 2 [m]."""
    return 0.5 * (top.cell_size_m - top.foil_thickness_m)


def hexagon_area_m2(apothem_m: float) -> float:
    """Area of a regular hexagon of apothem a, 2 sqrt(3) a^2 [m^2]."""
    return 2.0 * math.sqrt(3.0) * apothem_m ** 2


@dataclass(frozen=True)
class HoneycombLayout:
    """The cells of the top platform that hold particles.

    Attributes
    ----------
    centres_m : ndarray, (n, 2)
        Cell centres in the platform frame (origin at the platform centre) [m].
    orientation_rad : ndarray, (n,)
        Angle of each cell's first wall normal from the platform x axis [rad].
    cell_size_m, wall_thickness_m, core_height_m, inner_apothem_m : float
        Across flats (centre spacing), foil gauge, core height, centre to a wall's inner
        face [m].
    excluded_rim, excluded_insert : int
        Lattice cells left out because the rim or an insert cuts them.
    """

    centres_m: np.ndarray
    orientation_rad: np.ndarray
    cell_size_m: float
    wall_thickness_m: float
    core_height_m: float
    inner_apothem_m: float
    excluded_rim: int
    excluded_insert: int

    @property
    def n_cells(self) -> int:
        return int(self.centres_m.shape[0])

    @property
    def inner_area_m2(self) -> float:
        """Inner cross-section of one cell [m^2]."""
        return hexagon_area_m2(self.inner_apothem_m)


def _hex_vertices(centre, size, orientation):
    """Outer hexagon vertices (6, 2): circumradius size / sqrt(3), between the wall normals."""
    rc = size / math.sqrt(3.0)
    ang = orientation + math.pi / 6.0 + np.arange(6) * math.pi / 3.0
    return centre + rc * np.column_stack([np.cos(ang), np.sin(ang)])


def _dist_point_hexagon(p, verts):
    """Distance from point p to the filled convex polygon verts (0 inside)."""
    inside = True
    best = np.inf
    for k in range(len(verts)):
        a = verts[k]
        b = verts[(k + 1) % len(verts)]
        ab = b - a
        ap = p - a
        if ab[0] * ap[1] - ab[1] * ap[0] < 0.0:
            inside = False
        tt = min(max(np.dot(ap, ab) / np.dot(ab, ab), 0.0), 1.0)
        best = min(best, float(np.hypot(*(ap - tt * ab))))
    return 0.0 if inside else best


def _lattice(n_max: int, cell_size_m: float, orientation_rad: float) -> np.ndarray:
    """Centres (m, 2) [m] of the lattice cells i a1 + j a2, |i|, |j| <= n_max, in ring order:
    by distance from the origin, then by angle (rounded, so that symmetry ties are stable)."""
    s = cell_size_m
    a1 = s * np.array([math.cos(orientation_rad), math.sin(orientation_rad)])
    a2 = s * np.array([math.cos(orientation_rad + math.pi / 3), math.sin(orientation_rad + math.pi / 3)])
    pts = np.array([i * a1 + j * a2 for i in range(-n_max, n_max + 1) for j in range(-n_max, n_max + 1)])
    rad = np.round(np.hypot(pts[:, 0], pts[:, 1]) / s, 9)
    ang = np.round(np.mod(np.arctan2(pts[:, 1], pts[:, 0]), 2 * math.pi), 9)
    return pts[np.lexsort((ang, rad))]


@functools.lru_cache(maxsize=16)
def honeycomb_layout(top: TopPlatform, geometry: Geometry | None = None,
                     orientation_rad: float = 0.0) -> HoneycombLayout:
    """The full cells of the top platform's honeycomb, in a fixed (ring by ring) order (cached:
    a process asks for the same layout several times, 0.1 s each; its arrays are read-only).

    Parameters
    ----------
    top : TopPlatform
        Disc diameter, cell size, foil gauge, core height, insert diameter.
    geometry : Geometry, optional
        Joint layout; without it no insert is excluded.
    orientation_rad : float
        Angle of the first wall normal from the platform x axis [rad].
    """
    s = top.cell_size_m
    rim = top.radius_m
    joints = joint_points(geometry)[0][:, :2] if geometry is not None else np.zeros((0, 2))
    rin = 0.5 * top.insert_diameter_m
    cells = []
    n_rim = 0
    n_ins = 0
    for c in _lattice(int(math.ceil(2.0 * rim / s)) + 2, s, orientation_rad):
        if np.hypot(*c) > rim + s:
            continue
        verts = _hex_vertices(c, s, orientation_rad)
        if np.max(np.hypot(verts[:, 0], verts[:, 1])) > rim:
            n_rim += 1
            continue
        # only joints within the circumradius of the insert can reach it (the rest are farther
        # than rin from the hexagon, which lies inside its circumscribed circle)
        near = joints[np.hypot(*(joints - c).T) <= rin + (1.0 + 1e-9) * s / math.sqrt(3.0)]
        if any(_dist_point_hexagon(p, verts) < rin for p in near):
            n_ins += 1
            continue
        cells.append(c)
    cells = np.array(cells).reshape(-1, 2)
    orientation = np.full(len(cells), float(orientation_rad))
    cells.setflags(write=False)
    orientation.setflags(write=False)
    return HoneycombLayout(
        centres_m=cells,
        orientation_rad=orientation,
        cell_size_m=s, wall_thickness_m=top.foil_thickness_m, core_height_m=top.core_height_m,
        inner_apothem_m=inner_apothem_m(top), excluded_rim=n_rim, excluded_insert=n_ins)


def wall_normals(orientation_rad: np.ndarray) -> np.ndarray:
    """Outward unit wall normals (n, 6, 3) of cells with the given orientations."""
    o = np.asarray(orientation_rad, dtype=float).reshape(-1)
    ang = o[:, None] + np.arange(6)[None, :] * math.pi / 3.0
    out = np.zeros((len(o), 6, 3))
    out[:, :, 0] = np.cos(ang)
    out[:, :, 1] = np.sin(ang)
    return out


def patch_cells(n: int, cell_size_m: float, orientation_rad: float = 0.0) -> np.ndarray:
    """Centres (n, 2) of a compact patch of n honeycomb cells around the origin [m]."""
    n = check_integer("cells", n, 1)
    return _lattice(int(math.ceil(math.sqrt(n))) + 2, cell_size_m, orientation_rad)[:n]


def _moment_rows(c: np.ndarray) -> np.ndarray:
    """Rows (6, n): 1, x, y, x^2, y^2, x y of the cell centres."""
    x, y = c[:, 0], c[:, 1]
    return np.vstack([np.ones_like(x), x, y, x * x, y * y, x * y])


def representative_cells(layout: HoneycombLayout, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (k,) into the layout's cells and their weights (k,), summing to n_cells.

    ``k = 0`` (or ``k >= n_cells``) gives every cell with weight 1.  For ``k >= 7`` the
    weighted count, first and second moments of the centres equal the full layout's; ``k = 1``
    is the most central cell with weight ``n_cells`` (the count only).
    """
    n = layout.n_cells
    k = check_cell_count("particles.representative_cells", k)
    if k == 0 or k >= n:
        return np.arange(n), np.ones(n)
    c = layout.centres_m
    if k == 1:
        return np.array([int(np.argmin(np.hypot(c[:, 0], c[:, 1])))]), np.array([float(n)])
    r_disc = float(np.max(np.hypot(c[:, 0], c[:, 1])))
    idx, w0 = _cluster(c, k, r_disc)
    return idx, _match_moments(c, idx, w0, r_disc)


def _cluster(c: np.ndarray, k: int, r_disc: float) -> tuple[np.ndarray, np.ndarray]:
    """A deterministic k-means partition of the centres c (n, 2) [m] from a sunflower start
    over the disc of radius r_disc [m]: each cluster's most central cell (ascending indices)
    and the cluster sizes."""
    j = np.arange(k)
    rr = r_disc * np.sqrt((j + 0.5) / k)
    th = j * math.pi * (3.0 - math.sqrt(5.0))
    cen = np.column_stack([rr * np.cos(th), rr * np.sin(th)])
    for _ in range(100):
        d2 = ((c[:, None, :] - cen[None, :, :]) ** 2).sum(-1)
        lab = np.argmin(d2, axis=1)
        new = np.array([c[lab == q].mean(0) if np.any(lab == q) else cen[q] for q in range(k)])
        if np.allclose(new, cen, rtol=0, atol=1e-12):
            break
        cen = new
    d2 = ((c[:, None, :] - cen[None, :, :]) ** 2).sum(-1)
    lab = np.argmin(d2, axis=1)
    idx = np.array([int(np.argmin(np.where(lab == q, d2[:, q], np.inf))) for q in range(k)])
    w0 = np.array([np.count_nonzero(lab == q) for q in range(k)], dtype=float)
    order = np.argsort(idx)
    return idx[order], w0[order]


def _match_moments(c: np.ndarray, idx: np.ndarray, w0: np.ndarray, r_disc: float) -> np.ndarray:
    """Weights (k,) closest to w0 (relative change, least squares) whose weighted count, first
    and second moments of the centres c[idx] equal those of all centres c; kept positive."""
    k = len(idx)
    a = _moment_rows(c[idx])
    b = _moment_rows(c).sum(axis=1)
    # scale the rows for conditioning: moments in units of the disc radius
    sc = np.array([1.0, r_disc, r_disc, r_disc ** 2, r_disc ** 2, r_disc ** 2])
    a = a / sc[:, None]
    b = b / sc
    wm = np.diag(w0 ** 2)
    lam = np.linalg.solve(a @ wm @ a.T, b - a @ w0)
    w = w0 + wm @ a.T @ lam
    if np.any(w <= 0.0):
        from scipy.optimize import lsq_linear

        # minimise the relative change subject to the moments, with positive weights
        big = 1e6
        aa = np.vstack([big * a * w0[None, :], np.eye(k)])
        bb = np.concatenate([big * b, np.ones(k)])
        res = lsq_linear(aa, bb, bounds=(0.05, np.inf), method="bvls", tol=1e-14)
        w = res.x * w0
    return w


def spread_inertia(centres_m: np.ndarray, centre_m: np.ndarray, cell_load_kg: float) -> np.ndarray:
    """(3, 3) inertia [kg m^2] about the platform centre of a load `cell_load_kg` [kg] in every
    cell at `centres_m` (n, 2) [m], beyond the same loads all at `centre_m` (2,) [m]: what one
    representative cell leaves out of the cells' spread (its weight puts them at its own
    centre). Mass and first moments match where the centres' mean is `centre_m` (the
    built-in layout: 901 cells, centroid within 1e-18 m of its centre cell)."""
    n = centres_m.shape[0]
    c = np.zeros((n, 3))
    c[:, :2] = centres_m
    c0 = np.zeros(3)
    c0[:2] = centre_m
    j = cell_load_kg * (c.T @ c - n * np.outer(c0, c0))  # second moments sum m r r^T
    return np.eye(3) * np.trace(j) - j


def load_moments(centres_m: np.ndarray, weights: np.ndarray, local_xyz_m: np.ndarray,
                 particle_mass_kg: float, z_mid_m: float = 0.0):
    """Mass [kg], first moments (3,) [kg m] and inertia tensor (3,3) [kg m^2] about the
    platform centre of particle loads: every cell i holds particles at ``local_xyz_m``
    ((n_p, 3), cell frame) offset by its centre, counted ``weights[i]`` times."""
    p = np.asarray(local_xyz_m, dtype=float)
    mp = particle_mass_kg
    mass = 0.0
    first = np.zeros(3)
    inertia = np.zeros((3, 3))
    for (cx, cy), wt in zip(centres_m, weights):
        q = p + np.array([cx, cy, z_mid_m])
        mass += wt * mp * len(q)
        first += wt * mp * q.sum(0)
        r2 = (q * q).sum(1)
        inertia += wt * mp * (np.eye(3) * r2.sum() - q.T @ q)
    return mass, first, inertia

"""Honeycomb layout and representative-cell weights."""

import math

import numpy as np
import pytest

from mgsp_core.particles import honeycomb
from mgsp_core.validation import InputError


@pytest.fixture(scope="module")
def layout(design):
    return honeycomb.honeycomb_layout(design.top_platform, design.geometry)


def _segment_distance(p, a, b):
    """Distance (m,) from points p (m,) to the segments a-b (m,), all complex."""
    ab = b - a
    t = np.clip(((p - a) * np.conj(ab)).real / np.abs(ab) ** 2, 0.0, 1.0)
    return np.abs(p - (a + t * ab))


def test_cells_are_exactly_the_full_cells_clear_of_the_inserts(layout, design):
    """An independent count in complex arithmetic: every lattice cell whose six vertices lie in
    the rim and whose hexagon keeps half an insert diameter from each top joint, no other."""
    from mgsp_core.structure.geometry import joint_points

    top = design.top_platform
    s, rim, rin = top.cell_size_m, top.radius_m, 0.5 * top.insert_diameter_m
    n = int(rim / s) + 3
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
    c = s * (i + j * np.exp(1j * np.pi / 3)).ravel()
    verts = c[:, None] + s / math.sqrt(3) * np.exp(1j * (np.pi / 6 + np.arange(6) * np.pi / 3))
    inside_rim = np.max(np.abs(verts), axis=1) <= rim
    joints = joint_points(design.geometry)[0][:, :2] @ np.array([1.0, 1j])
    clear = np.ones(c.size, dtype=bool)
    for q in joints:
        near = np.zeros(c.size, dtype=bool)
        for k in range(6):  # within rin of an edge, or inside (every edge on its left)
            near |= _segment_distance(q, verts[:, k], verts[:, (k + 1) % 6]) < rin
        inside = np.all([((verts[:, (k + 1) % 6] - verts[:, k]) * np.conj(q - verts[:, k])).imag <= 0
                         for k in range(6)], axis=0)
        clear &= ~(near | inside)
    expected = c[inside_rim & clear]
    got = layout.centres_m @ np.array([1.0, 1j])
    assert layout.n_cells == expected.size
    assert layout.excluded_insert == np.count_nonzero(inside_rim & ~clear)
    key = lambda z: set(zip(np.round(z.real / s, 6), np.round(z.imag / s, 6)))  # noqa: E731
    assert key(got) == key(expected)
    # the layout has the joints' three-fold symmetry
    assert key(got * np.exp(2j * np.pi / 3)) == key(got)
    assert layout.inner_apothem_m == pytest.approx(0.5 * (s - top.foil_thickness_m), rel=1e-15)


def test_wall_normals_are_unit_and_sixty_degrees_apart():
    n = honeycomb.wall_normals(np.array([0.0, 0.3]))
    assert np.allclose(np.linalg.norm(n, axis=2), 1.0)
    assert np.allclose(np.einsum("ck,ck->c", n[:, 0], n[:, 1]), 0.5)


def _load(bed_xyz, layout, idx, w, mp):
    return honeycomb.load_moments(layout.centres_m[idx], w, bed_xyz, mp)


@pytest.mark.parametrize("k", [7, 8, 12, 19, 30, 61])
def test_representative_weights_match_mass_first_moments_and_inertia(layout, k):
    rng = np.random.default_rng(1)
    # a bed of 40 particles low in the cell (not centred: the bed CM is off the mid-plane)
    bed = np.column_stack([rng.uniform(-3e-3, 3e-3, 40), rng.uniform(-3e-3, 3e-3, 40),
                           rng.uniform(-4e-3, 0.0, 40)])
    mp = 3.27e-5
    full = _load(bed, layout, np.arange(layout.n_cells), np.ones(layout.n_cells), mp)
    idx, w = honeycomb.representative_cells(layout, k)
    assert len(idx) == k and np.all(w > 0)
    rep = _load(bed, layout, idx, w, mp)
    r = np.max(np.hypot(*layout.centres_m.T))
    assert rep[0] == pytest.approx(full[0], rel=5e-3), "mass"
    assert np.max(np.abs(rep[1] - full[1])) <= 5e-3 * full[0] * r, "first moments"
    assert np.max(np.abs(rep[2] - full[2])) <= 5e-3 * np.max(np.abs(full[2])), "inertia"


def test_one_cell_for_all_matches_mass_and_first_moments_not_the_spread(layout):
    """One representative: the centre cell, weighted by the number of cells; the mass and
    (on this layout, centred on that cell) the first moments match, the inertia lacks the
    cells' spread, which honeycomb.spread_inertia supplies (its sum restores the full inertia)."""
    rng = np.random.default_rng(1)
    bed = np.column_stack([rng.uniform(-3e-3, 3e-3, 40), rng.uniform(-3e-3, 3e-3, 40),
                           rng.uniform(-4e-3, 0.0, 40)])
    mp = 3.27e-5
    full = _load(bed, layout, np.arange(layout.n_cells), np.ones(layout.n_cells), mp)
    idx, w = honeycomb.representative_cells(layout, 1)
    assert np.hypot(*layout.centres_m[idx[0]]) == 0.0 and w.tolist() == [layout.n_cells]
    rep = _load(bed, layout, idx, w, mp)
    r = np.max(np.hypot(*layout.centres_m.T))
    assert rep[0] == pytest.approx(full[0], rel=1e-12), "mass"
    assert np.max(np.abs(rep[1] - full[1])) <= 1e-9 * full[0] * r, "first moments"
    assert np.max(np.abs(rep[2] - full[2])) > 0.5 * np.max(np.abs(full[2])), "the spread is most of it"

    spread = honeycomb.spread_inertia(layout.centres_m, layout.centres_m[idx[0]], rep[0] / layout.n_cells)
    assert np.max(np.abs(rep[2] + spread - full[2])) <= 1e-9 * np.max(np.abs(full[2]))


def test_all_cells_and_bad_counts(layout):
    idx, w = honeycomb.representative_cells(layout, 0)
    assert len(idx) == layout.n_cells and np.all(w == 1.0)
    with pytest.raises(InputError, match="representative_cells"):
        honeycomb.representative_cells(layout, 4)


def test_patch_is_compact():
    c = honeycomb.patch_cells(7, 0.01)
    assert np.allclose(c[0], 0.0) and np.allclose(np.hypot(*c[1:].T), 0.01)
    with pytest.raises(InputError, match="cells"):
        honeycomb.patch_cells(0, 0.01)

"""How a base input moves the honeycomb's cells (mgsp_core.coupled.kinematics): the quasi-static
limit against the rigid motion of the cells, and the default design's vertical input against
its sideways and rotational ones."""

import numpy as np
import pytest

from harness.case_design import ALIKE_BOUND, ALIKE_DAMPING, ALIKE_FREQUENCIES_HZ
from mgsp_core.coupled.kinematics import cell_motion, spread_from_vertical
from mgsp_core.particles.honeycomb import honeycomb_layout


def test_quasi_static_cells_move_with_the_base(design):
    """Far below the suspension modes the top body follows the base rigidly: a translation
    moves every cell by the base motion, a rotation about the base centre by theta x r; only
    Z moves them all alike and vertically, X and Y all sideways (a spread of 1)."""
    layout = honeycomb_layout(design.top_platform, design.geometry)
    r = np.column_stack([layout.centres_m, np.full(layout.n_cells, design.geometry.height_m)])
    f = [0.01]
    for k, axis in enumerate(("x", "y", "z")):
        expected = np.zeros((layout.n_cells, 3))
        expected[:, k] = 1.0
        np.testing.assert_allclose(cell_motion(design, axis, f)[0], expected, atol=1e-6)
    assert spread_from_vertical(design, "z", f) < 1e-6
    assert spread_from_vertical(design, "x", f) == pytest.approx(1.0, abs=1e-6)
    assert spread_from_vertical(design, "y", f) == pytest.approx(1.0, abs=1e-6)
    for k, axis in enumerate(("rx", "ry", "rz")):
        theta = np.zeros(3)
        theta[k] = 1.0
        np.testing.assert_allclose(cell_motion(design, axis, f)[0], np.cross(theta, r), atol=1e-6)
    # thetaZ moves every cell sideways, with its radius: the spread is the largest motion
    assert spread_from_vertical(design, "rz", f) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("axis", ["x", "y", "z", "rx", "ry", "rz"])
def test_only_z_moves_the_cells_alike_and_vertically(design, axis):
    """At the presets' rule (modes damped at 0.02, 1-1000 Hz) Z's cells lie within 0.5 % of the
    largest cell motion from one vertical motion, within 2 % at the design's own damping
    (1/600: the near-degenerate suspension modes mix more); every other input moves them
    sideways (a spread of 1)."""
    spread = spread_from_vertical(design, axis, ALIKE_FREQUENCIES_HZ, ALIKE_DAMPING)
    undamped = spread_from_vertical(design, axis, ALIKE_FREQUENCIES_HZ)
    if axis == "z":
        assert spread < 0.005 < ALIKE_BOUND and spread < undamped < 0.02
    else:
        assert spread > 0.99 and undamped > 0.99


def test_unknown_axis_is_refused(design):
    with pytest.raises(ValueError, match="input axis = 'q': choose from x, y, z, rx, ry, rz"):
        cell_motion(design, "q", [10.0])

"""How a base input moves the honeycomb's cells (mgsp_core.coupled.kinematics): the quasi-static
limit against the rigid motion of the cells, and the default design's translations against its
rotations."""

import numpy as np
import pytest

from harness.presets import ALIKE_BOUND, ALIKE_DAMPING, ALIKE_FREQUENCIES_HZ
from mgsp_core.coupled.kinematics import cell_motion, motion_spread
from mgsp_core.particles.honeycomb import honeycomb_layout


def test_quasi_static_cells_move_with_the_base(design):
    """Far below the suspension modes the top body follows the base rigidly: a translation
    moves every cell by the base motion, a rotation about the base centre by theta x r."""
    layout = honeycomb_layout(design.top_platform, design.geometry)
    r = np.column_stack([layout.centres_m, np.full(layout.n_cells, design.geometry.height_m)])
    f = [0.01]
    for k, axis in enumerate(("x", "y", "z")):
        expected = np.zeros((layout.n_cells, 3))
        expected[:, k] = 1.0
        np.testing.assert_allclose(cell_motion(design, axis, f)[0], expected, atol=1e-6)
        assert motion_spread(design, axis, f) < 1e-6
    for k, axis in enumerate(("rx", "ry", "rz")):
        theta = np.zeros(3)
        theta[k] = 1.0
        np.testing.assert_allclose(cell_motion(design, axis, f)[0], np.cross(theta, r), atol=1e-6)
    # thetaZ: the cells' mean motion vanishes by symmetry, so the spread is the largest motion
    assert motion_spread(design, "rz", f) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("axis", ["x", "y", "z", "rx", "ry", "rz"])
def test_translations_move_the_cells_alike_and_rotations_do_not(design, axis):
    """At the presets' rule (modes damped at 0.02, 1-1000 Hz) the translations spread by under
    2 % of the largest cell motion, the rotations by over 80 % (a cell moves with its distance
    from the axis); the design's own damping (1/600) gives more spread, the same split."""
    spread = motion_spread(design, axis, ALIKE_FREQUENCIES_HZ, ALIKE_DAMPING)
    undamped = motion_spread(design, axis, ALIKE_FREQUENCIES_HZ)
    if axis.startswith("r"):
        assert spread > 0.8 and undamped > 0.8
    else:
        assert spread < 0.02 < ALIKE_BOUND and undamped < 0.06
        assert undamped > spread, "damping spreads the near-degenerate suspension modes' mixing"


def test_unknown_axis_is_refused(design):
    with pytest.raises(ValueError, match="input axis = 'q': choose from x, y, z, rx, ry, rz"):
        cell_motion(design, "q", [10.0])

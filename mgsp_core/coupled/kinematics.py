"""How one base input moves the honeycomb's cells: the cells' steady motion from the linear model.

The coupled simulator carries every cell on the rigid top body, so a cell's walls move as
``u + theta x r`` of the body's steady response. Where one base input moves every cell alike,
a representative cell stands for any other and a case needs only the fewest representatives
that match the bed's mass and inertia (``harness.presets.SweepSettings.alike_cells``). The
default design over 1-1000 Hz, its modes damped at 0.02 (about what the particles give): the
cells' motion spreads by 1.7 % (X, Y) and 0.34 % (Z) of the largest cell motion, by 88 %
(thetaX, thetaY) and 100 % (thetaZ) under a rotation, which moves each cell with its distance
from the axis; at the design's own damping, 1/600, the suspension modes' near-degenerate
mixing raises the translations' to 5.4 % and 1.6 %.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mgsp_core.config import Design
from mgsp_core.interface import AXES
from mgsp_core.particles import honeycomb
from mgsp_core.structure.linear import transmissibility
from mgsp_core.structure.modal import reduced_model

__all__ = ["cell_motion", "motion_spread"]


def cell_motion(design: Design, axis: str, frequencies_hz, damping_ratio: float = 0.0) -> np.ndarray:
    """(n_f, n_cells, 3) complex steady motion of every honeycomb cell's centre [m per m or
    m per rad of base motion] for a unit base displacement along `axis` (one of AXES) at each
    frequency [Hz] (n_f,), from the design's reduced model without particles, each mode
    damped at least at `damping_ratio` [-]."""
    if axis not in AXES:
        raise ValueError(f"input axis = {axis!r}: choose from {', '.join(AXES)}")
    rm = reduced_model(design)
    rm = dataclasses.replace(rm, damping_ratio=np.maximum(rm.damping_ratio, damping_ratio))
    layout = honeycomb.honeycomb_layout(design.top_platform, design.geometry)
    centres = np.zeros((layout.n_cells, 3))
    centres[:, :2] = layout.centres_m
    maps = rm.point_map(centres + rm.platform_centre_m)  # (n_cells, 3, 6)
    top = transmissibility(rm, np.asarray(frequencies_hz, float))[:, AXES.index(axis), :]  # (6, n_f)
    return np.einsum("cij,jf->fci", maps, top)


def motion_spread(design: Design, axis: str, frequencies_hz, damping_ratio: float = 0.0) -> float:
    """The largest distance of any cell's motion from the cells' mean motion, at any of the
    frequencies [Hz], over the largest cell motion at any of them [-] (:func:`cell_motion`'s
    motion): 0 when one base input along `axis` moves every cell alike."""
    u = cell_motion(design, axis, frequencies_hz, damping_ratio)
    deviation = np.linalg.norm(u - u.mean(axis=1, keepdims=True), axis=2)
    return float(deviation.max() / np.linalg.norm(u, axis=2).max())

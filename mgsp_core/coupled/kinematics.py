"""How one base input moves the honeycomb's cells: the cells' steady motion from the linear model.

The coupled simulator carries every cell on the rigid top body, so a cell's walls move as
``u + theta x r`` of the body's steady response. Where one base input moves every cell alike
and vertically, the beds differ only by their packings, which a vertical motion hardly feels
(measured: Z at 93 % fill, another seed 0.2 % on every step, 7 representative cells instead of
14 within 0.6 %), and a case needs only the fewest representatives that match the bed's mass
and inertia, or one cell for all where the bed is jammed and shaken as a block
(``harness.presets.SweepSettings.alike_cells``, ``harness.case_design.jammed``). A sideways motion moves the cells
alike too (X: 1.7 % of the largest cell motion), but a dense bed's sliding depends on its
packing at the walls (X at 93 % fill: 7 cells put the peak 5.0 % below 14), so it does not
count. The default design over 1-1000 Hz, its modes damped at 0.02 (about what the particles
give): the cells' motion lies within 0.34 % of the largest cell motion from one vertical motion
under Z, 1.6 % at the design's own damping (1/600: the suspension modes' near-degenerate
mixing); under X, Y and the rotations not at all (100 %).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mgsp_core.config import Design
from mgsp_core.interface import AXES
from mgsp_core.particles import honeycomb
from mgsp_core.structure.modal import modal_transmissibility, reduced_model

__all__ = ["cell_motion", "spread_from_vertical"]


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
    top = modal_transmissibility(rm, np.asarray(frequencies_hz, float))[:, AXES.index(axis), :]  # (6, n_f)
    return np.einsum("cij,jf->fci", maps, top)


def spread_from_vertical(design: Design, axis: str, frequencies_hz, damping_ratio: float = 0.0) -> float:
    """The largest distance of any cell's motion from the cells' mean vertical motion, at any
    of the frequencies [Hz], over the largest cell motion at any of them [-]
    (:func:`cell_motion`'s motion): 0 when one base input along `axis` moves every cell alike
    and vertically, 1 when it moves them all sideways."""
    u = cell_motion(design, axis, frequencies_hz, damping_ratio)
    common = np.zeros_like(u)
    common[..., 2] = u[..., 2].mean(axis=1, keepdims=True)
    return float(np.linalg.norm(u - common, axis=2).max() / np.linalg.norm(u, axis=2).max())

"""Dynamic-isotropy design: joint geometry and leg stiffness that make the six suspension modes equal.

Dynamic isotropy means K = w^2 M about the suspended body's centre of mass, with M the
rigid-body mass matrix: all couplings cancel and the six modes share one frequency. The
unknowns are the platform separation, each group's radii and offset, and each group's
bellows axial stiffness; the group rotations are kept. ``model="ideal"`` solves with massless
axial springs between spherical joints; ``model="fe"`` solves with the beam-element model
(flexure bending and leg mass inside the solve), condensed onto the suspended body (Guyan).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import least_squares

from mgsp_core.config import Design, Geometry, LegGroup
from mgsp_core.structure.fem import build_fe_model
from mgsp_core.structure.geometry import ideal_stiffness, point_map, suspended_body
from mgsp_core.validation import InputError

__all__ = ["isotropy_residual", "condensed_matrices", "solve_design"]


def _with_params(design: Design, p: np.ndarray) -> Design:
    h, rt1, rb1, ps1, rt2, rb2, ps2, k1, k2 = (float(x) for x in p)
    g0, g1 = design.geometry.groups
    groups = (LegGroup(rt1, rb1, ps1, g0.rotation_rad, k1 * 1e5), LegGroup(rt2, rb2, ps2, g1.rotation_rad, k2 * 1e5))
    return dataclasses.replace(design, geometry=Geometry(height_m=h, groups=groups))


def _params(design: Design) -> np.ndarray:
    g0, g1 = design.geometry.groups
    return np.array([design.geometry.height_m, g0.top_radius_m, g0.base_radius_m, g0.offset_rad,
                     g1.top_radius_m, g1.base_radius_m, g1.offset_rad,
                     g0.axial_stiffness_n_per_m / 1e5, g1.axial_stiffness_n_per_m / 1e5])


def condensed_matrices(design: Design, model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness and mass (6, 6) of the suspension about the suspended body's CM, and that CM (3,).

    ``ideal``: the ideal-joint stiffness and the rigid body's mass matrix. ``fe``: the beam model
    condensed statically onto the top body (exact stiffness, Guyan mass), base held fixed.
    """
    body = suspended_body(design)
    cm = body.cm_m
    if model == "ideal":
        return ideal_stiffness(design.geometry, cm), body.mass_matrix(cm), cm
    if model != "fe":
        raise ValueError(f"model = {model!r}: must be 'ideal' or 'fe'")
    fe = build_fe_model(design)
    kss, _, _, _ = fe.blocks(fe.k)
    mss, _, _, _ = fe.blocks(fe.m)
    t = np.vstack([np.eye(6), -np.linalg.solve(kss[6:, 6:], kss[6:, :6])])
    # top DOFs are at the payload CM: move them to the suspended CM
    move = np.eye(6)
    move[:3, :] = point_map(fe.ref_m - cm)  # u_ref = u_cm + theta x (ref - cm)
    kc = move.T @ (t.T @ kss @ t) @ move
    mc = move.T @ (t.T @ mss @ t) @ move
    return kc, mc, cm


def isotropy_residual(design: Design, model: str, target_hz: float) -> np.ndarray:
    """Upper triangle (21,) of D^-1 (K - w^2 M) D^-1, D = sqrt(diag(w^2 M)): zero when isotropic."""
    k, m, _ = condensed_matrices(design, model)
    w2 = (2.0 * math.pi * target_hz) ** 2
    d = 1.0 / np.sqrt(w2 * np.diag(m))
    r = d[:, None] * (k - w2 * m) * d[None, :]
    return r[np.triu_indices(6)]


def solve_design(design: Design, model: str = "fe", target_hz: float | None = None) -> Design:
    """The design with geometry and leg stiffnesses solved for dynamic isotropy.

    Starts from the design's own geometry and keeps to ``design.design`` bounds
    (heights, smallest radius, rim margins). Raises InputError when no isotropic
    design is found within them.
    """
    t = design.design
    target = t.target_frequency_hz if target_hz is None else target_hz
    top_max = design.top_platform.radius_m - t.rim_margin_m
    base_max = design.base_platform.diameter_m / 2 - t.rim_margin_m
    lo = np.array([t.min_height_m, t.min_radius_m, t.min_radius_m, -math.pi,
                   t.min_radius_m, t.min_radius_m, -math.pi, 0.01, 0.01])
    hi = np.array([t.max_height_m, top_max, base_max, math.pi, top_max, base_max, math.pi, 100.0, 100.0])
    p0 = np.clip(_params(design), lo + 1e-9, hi - 1e-9)

    def fun(p):
        try:
            return isotropy_residual(_with_params(design, p), model, target)
        except (InputError, ValueError):
            return np.full(21, 10.0)

    sol = least_squares(fun, p0, bounds=(lo, hi), x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14,
                        max_nfev=2000)
    out = _with_params(design, sol.x)
    if np.max(np.abs(sol.fun)) > 1e-3:
        raise InputError(f"design: no dynamically isotropic geometry within the bounds "
                          f"(largest scaled residual {np.max(np.abs(sol.fun)):.3g}); widen design bounds "
                          f"or change the payload, legs or target_frequency_hz = {target:g}")
    return out

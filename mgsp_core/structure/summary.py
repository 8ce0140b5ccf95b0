"""Design summary: geometry, leg stiffnesses, natural frequencies and mode shapes of both models.

Returns plain data (the ``mgsp design --json`` contract); printing is the CLI's job.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from mgsp_core.config import Design, design_to_dict
from mgsp_core.interface import AXES
from mgsp_core.structure.geometry import (
    RigidBody,
    dii,
    joint_points,
    leg_axial_stiffness,
    natural_frequencies_hz,
    payload_body,
    point_map,
    suspended_body,
)
from mgsp_core.structure.isotropy import condensed_matrices
from mgsp_core.structure.modal import reduced_model

__all__ = ["design_summary", "describe_mode"]


def _body(b: RigidBody) -> dict:
    return {"mass_kg": float(b.mass_kg), "inertia_kgm2": np.asarray(b.inertia_kgm2).tolist(),
            "cm_m": np.asarray(b.cm_m).tolist()}


def describe_mode(shape: np.ndarray, mass: np.ndarray) -> str:
    """One line naming the DOFs that carry a rigid-body mode's kinetic energy, e.g. 'x 71% + ry 29%'.

    shape (6,) top-body motion at the CM [m, rad]; mass (6, 6) the body's mass matrix there.
    """
    share = np.abs(shape * (mass @ shape))
    share /= share.sum()
    order = np.argsort(share)[::-1]
    parts = [f"{AXES[j]} {100 * share[j]:.0f}%" for j in order if share[j] >= 0.05]
    return " + ".join(parts)


def design_summary(design: Design) -> dict:
    """Everything ``mgsp design`` reports, as JSON-ready data (SI units, origin at the base centre)."""
    top, base = joint_points(design.geometry)
    k_legs = leg_axial_stiffness(design.geometry)
    body = suspended_body(design)
    k_i, m_i, _ = condensed_matrices(design, "ideal")
    f_ideal = natural_frequencies_hz(k_i, m_i)
    rm = reduced_model(design)
    f_fe = rm.all_frequencies_hz
    # rigid-body mode shapes of the FE model, moved to the suspended CM
    _, m_c, cm = condensed_matrices(design, "fe")
    move = np.eye(6)
    move[:3, :] = point_map(rm.ref_m - cm)
    shapes = np.linalg.solve(move, rm.phi_top[:, :6])  # CM motion from motion at the payload CM
    _, v = eigh(k_i, m_i)
    return {
        "payload": _body(payload_body(design)),
        "suspended": _body(body),
        "legs": [{"top_m": top[i].tolist(), "base_m": base[i].tolist(),
                  "axial_stiffness_n_per_m": float(k_legs[i])} for i in range(6)],
        "geometry": design_to_dict(design)["geometry"],
        "natural_frequencies_hz": {"ideal": f_ideal.tolist(), "fe": f_fe[:max(12, 6)].tolist()},
        "dii": {"ideal": dii(f_ideal), "fe": dii(f_fe)},
        "modes": {
            "ideal": [describe_mode(v[:, i], m_i) for i in range(6)],
            "fe": [describe_mode(shapes[:, i], m_c) for i in range(6)],
        },
        "target_frequency_hz": design.design.target_frequency_hz,
        "kept_modes": rm.n_modes,
        "cutoff_hz": design.structure.cutoff_hz,
    }

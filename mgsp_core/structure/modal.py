"""Modal reduction of the FE model for a rigid base moving in 6 DOF (the paper's Eqs. 3-4).

The structure's motion is split into the quasi-static rigid motion that follows the base and
fixed-base modes: x_s = R x_b + Phi q, with R = -K_ss^-1 K_sb. Eq. 4 becomes

    q'' + 2 zeta Omega q' + Omega^2 q = Phi^T f_s - L x_b'',    L = Phi^T (M_ss R + M_sb),

which is exact for the kept modes; R carries the static response of all modes, so the
static transmissibility is exactly 1 whatever the cutoff. The top platform and payload are one
rigid body whose 6 DOFs (at the payload CM) are y = R_top x_b + Phi_top q; every force on
the top platform enters as the wrench W (at the payload CM) through Phi_top^T W.

:class:`ReducedModel` is the one interface between the structure and everything else; its
direct modal sums (:func:`modal_transmissibility`, :func:`leg_transmissibility`) are numpy
only, for callers that need a steady response without python-control's import (1.5-2.5 s);
:mod:`mgsp_core.structure.linear` is the python-control reference of the same model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh
from threadpoolctl import threadpool_limits

from mgsp_core.config import Design
from mgsp_core.structure.fem import FEModel, build_fe_model, leg_maps
from mgsp_core.structure.geometry import point_map

__all__ = ["ReducedModel", "leg_transmissibility", "modal_transmissibility", "reduce", "reduced_model"]


@dataclass(frozen=True)
class ReducedModel:
    """The structure reduced to n fixed-base modes (mass-normalised), base motion in 6 DOF.

    Attributes
    ----------
    omega_rad_s : (n,) natural frequencies [rad/s], ascending
    damping_ratio : (n,) modal damping ratios [-]
    phi_top : (6, n) top-body (payload CM) motion per unit modal coordinate [m, rad]
    rigid_top : (6, 6) top-body motion per unit static base motion, R_top [m/m, ...]
    participation : (n, 6) L = Phi^T (M_ss R + M_sb), the base-acceleration load; L^T is also
        the base reaction per unit modal acceleration
    reaction_base : (6, 6) (R^T M_ss + M_bs) R + R^T M_sb + M_bb: rigid mass of the structure at
        the base origin [kg, kg m, kg m^2]
    ref_m : (3,) the payload CM, reference point of the top body's DOFs [m]
    platform_centre_m : (3,) the top platform's centre (mid-plane) [m]
    all_frequencies_hz : (n_s,) every fixed-base natural frequency of the FE model [Hz]
    stroke_modal, stroke_rigid : (6, n), (6, 6) the bellows' elongations [m] per unit modal
        coordinate and per unit static base motion (:class:`~mgsp_core.structure.fem.LegMaps`)
    hinge_modal, hinge_rigid : (12, 3, n), (12, 3, 6) the bending rotation across each
        flexural hinge [rad], likewise (leg by leg, base hinge then top hinge)
    """

    omega_rad_s: np.ndarray
    damping_ratio: np.ndarray
    phi_top: np.ndarray
    rigid_top: np.ndarray
    participation: np.ndarray
    reaction_base: np.ndarray
    ref_m: np.ndarray
    platform_centre_m: np.ndarray
    all_frequencies_hz: np.ndarray
    stroke_modal: np.ndarray
    stroke_rigid: np.ndarray
    hinge_modal: np.ndarray
    hinge_rigid: np.ndarray

    @property
    def n_modes(self) -> int:
        return self.omega_rad_s.size

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega_rad_s / (2.0 * math.pi)

    def point_map(self, points_m: np.ndarray) -> np.ndarray:
        """(n_p, 3, 6) maps from top-body DOFs to the translation of points (n_p, 3) [m] of the
        top platform (global coordinates at rest)."""
        pts = np.atleast_2d(np.asarray(points_m, float))
        return np.stack([point_map(p - self.ref_m) for p in pts])

    def wrench_at_ref(self, force_n: np.ndarray, point_m: np.ndarray) -> np.ndarray:
        """(6,) wrench at the payload CM of a force (3,) [N] applied at point (3,) [m]."""
        return point_map(np.asarray(point_m, float) - self.ref_m).T @ np.asarray(force_n, float)


def reduce(fe: FEModel, damping_ratio: float, cutoff_hz: float, platform_centre_m: np.ndarray) -> ReducedModel:
    """Reduce an FE model to its fixed-base modes up to cutoff_hz [Hz] (at least six kept).

    Computed on one BLAS thread, so that every process gets bitwise the same reduced model.
    """
    with threadpool_limits(limits=1):
        return _reduce(fe, damping_ratio, cutoff_hz, platform_centre_m)


def _reduce(fe: FEModel, damping_ratio: float, cutoff_hz: float, platform_centre_m: np.ndarray) -> ReducedModel:
    mss, msb, mbs, mbb = fe.blocks(fe.m)
    kss, _, _, _ = fe.blocks(fe.k)
    d = 1.0 / np.sqrt(np.diag(mss))  # diagonal scaling: cond(M) from ~1e11 to ~1e2
    w2, v = eigh(d[:, None] * kss * d[None, :], d[:, None] * mss * d[None, :])
    r = fe.rigid_map()
    w2 = np.clip(w2, 0.0, None)
    phi = d[:, None] * v
    freqs = np.sqrt(w2) / (2.0 * math.pi)
    n = max(6, int(np.searchsorted(freqs, cutoff_hz, side="right")))
    phi = phi[:, :n]
    inertial = mss @ r + msb
    legs = leg_maps(fe)
    return ReducedModel(
        omega_rad_s=np.sqrt(w2[:n]),
        damping_ratio=np.full(n, damping_ratio),
        phi_top=phi[:6].copy(),
        rigid_top=r[:6].copy(),
        participation=phi.T @ inertial,
        reaction_base=r.T @ inertial + mbs @ r + mbb,
        ref_m=fe.ref_m.copy(),
        platform_centre_m=np.asarray(platform_centre_m, float).copy(),
        all_frequencies_hz=freqs,
        stroke_modal=legs.stroke_s @ phi,
        stroke_rigid=legs.stroke_s @ r,
        hinge_modal=legs.hinge_s @ phi,
        hinge_rigid=legs.hinge_s @ r + legs.hinge_b,
    )


def reduced_model(design: Design, added_top_mass=None) -> ReducedModel:
    """The design's reduced model with its structure settings (damping ratio, cutoff);
    `added_top_mass` as :func:`~mgsp_core.structure.fem.build_fe_model`'s."""
    st = design.structure
    return reduce(build_fe_model(design, added_top_mass), st.damping_ratio, st.cutoff_hz,
                  np.array([0.0, 0.0, design.geometry.height_m]))


def _modal_gain(rm: ReducedModel, f_hz: np.ndarray) -> np.ndarray:
    """(n, n_f) modal coordinate per unit participation-weighted base displacement,
    w^2 / (Omega^2 - w^2 + 2 j zeta Omega w)."""
    w = 2.0 * math.pi * np.asarray(f_hz, float)
    om, z = rm.omega_rad_s[:, None], rm.damping_ratio[:, None]
    return w**2 / (om**2 - w**2 + 2j * z * om * w)


def modal_transmissibility(rm: ReducedModel, f_hz: np.ndarray) -> np.ndarray:
    """Direct modal sum of the displacement transmissibility (6, 6, n_f), payload CM / base:
    R_top + Phi_top diag(w^2 / (Omega^2 - w^2 + 2 j zeta Omega w)) L."""
    return rm.rigid_top[:, :, None] + np.einsum("im,mf,mj->ijf", rm.phi_top, _modal_gain(rm, f_hz),
                                                rm.participation)


def added_mass_transmissibility(rm: ReducedModel, f_hz: np.ndarray, added_top_mass: np.ndarray) -> np.ndarray:
    """The displacement transmissibility (6, 6, n_f), payload CM / base, of the reduced model
    with a mass matrix `added_top_mass` (6, 6) [kg, kg m, kg m^2] added to its top body about
    ``rm.ref_m``, in the model's own modes, which it couples: (Omega^2 + 2 j zeta Omega w -
    w^2 (I + P)) q = w^2 (L + Phi_top^T dM R_top), P = Phi_top^T dM Phi_top. A complex matrix
    is a mass with a loss; with zero added it is :func:`modal_transmissibility`."""
    w = 2.0 * math.pi * np.asarray(f_hz, float)
    dm = np.asarray(added_top_mass)
    coupling = rm.phi_top.T @ dm @ rm.phi_top
    load = rm.participation + rm.phi_top.T @ dm @ rm.rigid_top
    stiff = np.diag(rm.omega_rad_s**2).astype(complex)
    eye = np.eye(rm.n_modes)
    out = np.empty((6, 6, w.size), dtype=complex)
    for i, wi in enumerate(w):
        a = stiff + np.diag(2j * rm.damping_ratio * rm.omega_rad_s * wi) - wi**2 * (eye + coupling)
        out[:, :, i] = rm.rigid_top + rm.phi_top @ np.linalg.solve(a, wi**2 * load)
    return out


def leg_transmissibility(rm: ReducedModel, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the legs endure per unit base displacement, by the same modal sum: the bellows'
    elongations (6, 6, n_f) [m per m or rad] and the bending rotation across each flexural
    hinge (12, 3, 6, n_f) [rad per m or rad] (see :class:`ReducedModel`)."""
    g = _modal_gain(rm, f_hz)
    stroke = rm.stroke_rigid[:, :, None] + np.einsum("im,mf,mj->ijf", rm.stroke_modal, g, rm.participation)
    hinge = rm.hinge_rigid[..., None] + np.einsum("ham,mf,mj->hajf", rm.hinge_modal, g, rm.participation)
    return stroke, hinge

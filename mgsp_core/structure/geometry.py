"""Joint layout, rigid-body mass and the ideal-joint stiffness of the two-circle platform.

Coordinates: origin at the base platform's centre, z up; base joints in z = 0, top joints
in the top platform's mid-plane z = H. Six-vectors are [x, y, z, rx, ry, rz] in
[m, m, m, rad, rad, rad] (small rotations); 6x6 matrices act on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mgsp_core.config import Design, Geometry
from mgsp_core.validation import fail

__all__ = [
    "RigidBody",
    "skew",
    "point_map",
    "joint_points",
    "built_joint_points",
    "payload_cm",
    "leg_vectors",
    "legs_between",
    "leg_axial_stiffness",
    "suspended_body",
    "payload_body",
    "platform_body",
    "ideal_stiffness",
    "closed_form_stiffness",
    "natural_frequencies_hz",
    "dii",
]


@dataclass(frozen=True)
class RigidBody:
    """A rigid body: mass [kg], CM position (3,) [m], inertia tensor about the CM (3, 3) [kg m^2]."""

    mass_kg: float
    cm_m: np.ndarray
    inertia_kgm2: np.ndarray

    def mass_matrix(self, ref_m: np.ndarray) -> np.ndarray:
        """6x6 mass matrix for small motions of a reference point ref_m (3,) [m] of the body."""
        r = np.asarray(self.cm_m, float) - np.asarray(ref_m, float)
        t = point_map(r)
        m = self.mass_kg * t.T @ t
        m[3:, 3:] += self.inertia_kgm2
        return m

    def __add__(self, other: "RigidBody") -> "RigidBody":
        m = self.mass_kg + other.mass_kg
        cm = (self.mass_kg * np.asarray(self.cm_m) + other.mass_kg * np.asarray(other.cm_m)) / m
        j = self.mass_matrix(cm)[3:, 3:] + other.mass_matrix(cm)[3:, 3:]
        return RigidBody(m, cm, j)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix S(v) with S(v) w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def point_map(r: np.ndarray) -> np.ndarray:
    """3x6 map from a body's 6-DOF motion at a reference point to the translation of the
    point at offset r (3,) [m] from it: u + theta x r."""
    t = np.zeros((3, 6))
    t[:, :3] = np.eye(3)
    t[:, 3:] = -skew(np.asarray(r, float))
    return t


def joint_points(geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Top and base joint positions, each (6, 3) [m]; legs 0-2 are group 0, legs 3-5 group 1."""
    top = np.zeros((6, 3))
    base = np.zeros((6, 3))
    for g, grp in enumerate(geometry.groups):
        for i in range(3):
            a = grp.rotation_rad + i * 2.0 * math.pi / 3.0
            b = a + grp.offset_rad
            top[3 * g + i] = (grp.top_radius_m * math.cos(a), grp.top_radius_m * math.sin(a),
                              geometry.height_m)
            base[3 * g + i] = (grp.base_radius_m * math.cos(b), grp.base_radius_m * math.sin(b), 0.0)
    return top, base


def leg_vectors(geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Unit leg axes base -> top (6, 3) and leg lengths (6,) [m] of the nominal joints."""
    return legs_between(*joint_points(geometry))


def legs_between(top: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit leg axes base -> top (6, 3) and leg lengths (6,) [m] between joints (6, 3) [m]."""
    d = top - base
    length = np.linalg.norm(d, axis=1)
    return d / length[:, None], length


def leg_axial_stiffness(geometry: Geometry) -> np.ndarray:
    """Axial stiffness of each of the six legs (6,) [N/m]."""
    return np.repeat([g.axial_stiffness_n_per_m for g in geometry.groups], 3)


def built_joint_points(design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Top and base joint positions (6, 3) [m] of the built isolator: the nominal ones moved by
    the design's deviations (:meth:`~mgsp_core.config.Deviations.drawn`)."""
    d = design.deviations.drawn()
    top, base = joint_points(design.geometry)
    return top + np.array(d.top_joint_offsets_m), base + np.array(d.base_joint_offsets_m)


def payload_cm(design: Design) -> np.ndarray:
    """The payload's centre of mass (3,) [m] of the built isolator (nominal plus deviation)."""
    d = design.deviations.drawn()
    return np.array([0.0, 0.0, design.geometry.height_m + design.payload.cm_height_m]) + d.payload_cm_offset_m


def payload_body(design: Design) -> RigidBody:
    """The payload alone, in global coordinates (its CM and products of inertia deviated)."""
    p = design.payload
    xy, xz, yz = design.deviations.drawn().payload_inertia_products_kgm2
    inertia = np.array(p.inertia_kgm2) + np.array([[0.0, xy, xz], [xy, 0.0, yz], [xz, yz, 0.0]])
    if np.min(np.linalg.eigvalsh(inertia)) <= 0.0:
        fail("deviations.payload_inertia_products_kgm2", [xy, xz, yz],
             "make the payload's inertia tensor indefinite; choose smaller products")
    return RigidBody(p.mass_kg, payload_cm(design), inertia)


def platform_body(design: Design) -> RigidBody:
    """The top platform: sandwich disc (face sheets and smeared core) plus the six joint inserts."""
    tp = design.top_platform
    area = math.pi * tp.radius_m ** 2
    m_disc = area * (2.0 * tp.face_sheet_thickness_m * tp.face_sheet_density_kg_m3
                     + tp.core_height_m * tp.core_density_kg_m3)
    r2, t2 = tp.radius_m ** 2, tp.thickness_m ** 2
    j = m_disc * np.diag([r2 / 4 + t2 / 12, r2 / 4 + t2 / 12, r2 / 2])
    body = RigidBody(m_disc, np.array([0.0, 0.0, design.geometry.height_m]), j)
    top, _ = joint_points(design.geometry)
    for p in top:
        body = body + RigidBody(tp.insert_mass_kg, p, np.zeros((3, 3)))
    return body


def suspended_body(design: Design) -> RigidBody:
    """The rigid body the legs carry: payload and top platform together."""
    return payload_body(design) + platform_body(design)


def ideal_stiffness(geometry: Geometry, ref_m: np.ndarray) -> np.ndarray:
    """Ideal-joint stiffness (6, 6) [N/m, N, N m/rad] about ref_m (3,) [m]: massless axial
    springs between spherical joints, K = sum_i k_i J_i^T J_i, J_i = [n_i, (t_i - ref) x n_i]."""
    n, _ = leg_vectors(geometry)
    top, _ = joint_points(geometry)
    k = leg_axial_stiffness(geometry)
    jac = np.hstack([n, np.cross(top - np.asarray(ref_m, float), n)])
    return (jac * k[:, None]).T @ jac


def closed_form_stiffness(geometry: Geometry, cm_height_m: float) -> np.ndarray:
    """The notes' closed form of the ideal-joint stiffness (6, 6) about a point on the axis
    cm_height_m [m] above the top joint plane (a direct transcription, used as a check)."""
    k6 = np.zeros((6, 6))
    h, hc = geometry.height_m, cm_height_m
    for g in geometry.groups:
        rt, rb, psi = g.top_radius_m, g.base_radius_m, g.offset_rad
        dx, dy = rt - rb * math.cos(psi), -rb * math.sin(psi)
        c = 3.0 * g.axial_stiffness_n_per_m / (dx * dx + dy * dy + h * h)
        kxx = c * (dx * dx + dy * dy) / 2
        krx = c * (hc * hc * dy * dy + (hc * dx + rt * h) ** 2) / 2
        a = c * rt * rb * h * math.sin(psi) / 2
        b = -c * (hc * (dx * dx + dy * dy) + rt * h * dx) / 2
        k6 += np.diag([kxx, kxx, c * h * h, krx, krx, c * rt * rt * rb * rb * math.sin(psi) ** 2])
        k6[0, 3] += a
        k6[1, 4] += a
        k6[2, 5] += -2 * a
        k6[0, 4] += b
        k6[1, 3] += -b
    return np.triu(k6) + np.triu(k6, 1).T


def natural_frequencies_hz(k: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Natural frequencies [Hz] of K x = w^2 M x, ascending."""
    from scipy.linalg import eigh

    w2 = eigh(k, m, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def dii(frequencies_hz: np.ndarray) -> float:
    """Dynamic isotropy index of the first six modes: w_max / w_min."""
    f = np.sort(np.asarray(frequencies_hz))[:6]
    return float(f[-1] / f[0])

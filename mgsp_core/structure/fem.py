"""Finite-element model of the MGSP (the paper's Eqs. 1-2).

Each leg is a chain of 3D Euler-Bernoulli beam elements with consistent mass, base to top:
flexural hinge, connector, bellows, connector, flexural hinge. The top platform and the
payload form one rigid body whose six DOFs sit at the payload's centre of mass; the base
platform is one rigid 6-DOF node at the origin. Leg end nodes are slaves of those bodies.
DOFs are ordered x = [x_s, x_b]: x_s = [top body (6), interior leg nodes (6 each)],
x_b = the base node (6). Units: m, rad, kg, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mgsp_core.config import Design
from mgsp_core.structure.geometry import (
    built_joint_points,
    legs_between,
    payload_cm,
    point_map,
    suspended_body,
)

__all__ = ["Section", "FEModel", "LegMaps", "beam_element", "leg_sections", "build_fe_model", "leg_maps"]


@dataclass(frozen=True)
class Section:
    """A uniform beam element: length [m], EA [N], GJ [N m^2], EI [N m^2] (both bending planes),
    mass per length rho_a [kg/m] and polar mass moment per length rho_j [kg m]."""

    length_m: float
    ea_n: float
    gj_nm2: float
    ei_nm2: float
    rho_a_kg_m: float
    rho_j_kg_m: float


def beam_element(s: Section) -> tuple[np.ndarray, np.ndarray]:
    """Local 12x12 stiffness and consistent mass; node DOFs [u, v, w, rx, ry, rz], x along the beam."""
    L = s.length_m
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    rod_m = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    for idx, ka, ma in (((0, 6), s.ea_n / L, s.rho_a_kg_m * L), ((3, 9), s.gj_nm2 / L, s.rho_j_kg_m * L)):
        k[np.ix_(idx, idx)] += ka * bar
        m[np.ix_(idx, idx)] += ma * rod_m
    kb = s.ei_nm2 / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                     [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    mb = s.rho_a_kg_m * L / 420.0 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                               [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    flip = np.diag([1.0, -1.0, 1.0, -1.0])  # the x-z plane: w with -ry takes the place of v with rz
    for idx, f in (((1, 5, 7, 11), np.eye(4)), ((2, 4, 8, 10), flip)):
        k[np.ix_(idx, idx)] += f @ kb @ f
        m[np.ix_(idx, idx)] += f @ mb @ f
    return k, m


def _rotation(axis: np.ndarray) -> np.ndarray:
    """3x3 matrix whose rows are the local x (along axis), y and z directions."""
    ex = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(ex[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ey = np.cross(helper, ex)
    ey /= np.linalg.norm(ey)
    return np.vstack([ex, ey, np.cross(ex, ey)])


def leg_sections(design: Design, leg_length_m: float, axial_stiffness_n_per_m: float) -> list[Section]:
    """The elements of one leg, base to top; the connectors take the length hinges and bellows leave."""
    leg, st = design.leg, design.structure
    h, b, c = leg.hinge, leg.bellows, leg.connector
    lc = 0.5 * (leg_length_m - 2.0 * h.length_m - b.length_m)
    if lc <= 0.0:
        raise ValueError(f"leg length {leg_length_m:g} m leaves no room for the connectors "
                         f"(hinges + bellows = {2 * h.length_m + b.length_m:g} m)")
    a_h, i_h = math.pi * h.diameter_m**2 / 4, math.pi * h.diameter_m**4 / 64
    a_c = math.pi * (c.outer_diameter_m**2 - c.inner_diameter_m**2) / 4
    i_c = math.pi * (c.outer_diameter_m**4 - c.inner_diameter_m**4) / 64
    hinge = [Section(h.length_m / st.elements_per_hinge, h.youngs_modulus_pa * a_h,
                     h.shear_modulus_pa * 2 * i_h, h.youngs_modulus_pa * i_h,
                     h.density_kg_m3 * a_h, h.density_kg_m3 * 2 * i_h)] * st.elements_per_hinge
    conn = [Section(lc / st.elements_per_connector, c.youngs_modulus_pa * a_c,
                    c.shear_modulus_pa * 2 * i_c, c.youngs_modulus_pa * i_c,
                    c.density_kg_m3 * a_c, c.density_kg_m3 * 2 * i_c)] * st.elements_per_connector
    rho_a = b.mass_kg / b.length_m
    bel = [Section(b.length_m / st.elements_per_bellows, axial_stiffness_n_per_m * b.length_m,
                   b.torsional_stiffness_nm_per_rad * b.length_m, b.bending_stiffness_nm_per_rad * b.length_m,
                   rho_a, rho_a * (0.5 * b.mean_diameter_m) ** 2)] * st.elements_per_bellows
    return hinge + conn + bel + conn + hinge


@dataclass(frozen=True)
class FEModel:
    """Assembled mass and stiffness, partitioned into structure (s) and base (b) DOFs.

    ``m`` and ``k`` are (n, n) with n = n_s + 6, the base DOFs last. ``ref_m`` (3,) is the
    payload CM, the reference point of the top body's DOFs 0-5; the base node is at the origin.
    """

    m: np.ndarray
    k: np.ndarray
    n_s: int
    ref_m: np.ndarray
    node_xyz_m: np.ndarray  # (n_nodes, 3), interior leg nodes in DOF order
    #: (6, 4) per leg, the first DOF of the interior nodes at: the base hinge's top end, the
    #: bellows' bottom and top ends, the top hinge's bottom end
    leg_nodes: np.ndarray
    #: (6, 3) unit leg axes, base to top
    leg_axes: np.ndarray

    @property
    def s(self) -> slice:
        return slice(0, self.n_s)

    @property
    def b(self) -> slice:
        return slice(self.n_s, self.n_s + 6)

    def blocks(self, a: np.ndarray):
        """(a_ss, a_sb, a_bs, a_bb) of a full matrix."""
        s, b = self.s, self.b
        return a[s, s], a[s, b], a[b, s], a[b, b]

    def rigid_map(self) -> np.ndarray:
        """R = -K_ss^-1 K_sb (n_s, 6): the structure's motion under a static rigid base motion."""
        kss, ksb, _, _ = self.blocks(self.k)
        return -np.linalg.solve(kss, ksb)

    def gravity_load(self, g_m_s2: float) -> np.ndarray:
        """Consistent gravity load on the structure DOFs (n_s,) [N, N m] with the base held."""
        mss, msb, _, _ = self.blocks(self.m)
        ez = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        return -g_m_s2 * (mss @ (self.rigid_map() @ ez) + msb @ ez)


def _slave(offset: np.ndarray) -> np.ndarray:
    """6x6 map from a rigid body's DOFs at its reference point to a node at offset (3,) [m]."""
    g = np.eye(6)
    g[:3, :] = point_map(offset)
    return g


def build_fe_model(design: Design, added_top_mass=None) -> FEModel:
    """Assemble the MGSP's beam-element model for a design, as built (its deviations applied:
    joints, leg stiffnesses, payload CM and products of inertia). `added_top_mass` (6, 6)
    [kg, kg m, kg m^2], optional: a mass matrix added to the top body's about the payload's CM
    (:func:`~mgsp_core.structure.geometry.payload_cm`), such as a bed's particles."""
    top, base = built_joint_points(design)
    axes, lengths = legs_between(top, base)
    ref = payload_cm(design)
    factors = design.deviations.drawn().leg_stiffness_factors
    legs = [leg_sections(design, lengths[i], design.geometry.groups[i // 3].axial_stiffness_n_per_m * factors[i])
            for i in range(6)]
    n_s = 6 + 6 * sum(len(secs) - 1 for secs in legs)
    n = n_s + 6
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    M[:6, :6] = suspended_body(design).mass_matrix(ref)
    top_dofs, base_dofs = np.arange(6), np.arange(n_s, n)
    nodes = []
    eh, ec, eb = (design.structure.elements_per_hinge, design.structure.elements_per_connector,
                  design.structure.elements_per_bellows)
    leg_nodes = np.zeros((6, 4), dtype=int)
    for i, secs in enumerate(legs):
        first = 6 + 6 * len(nodes)  # node k of the leg ends its element k
        leg_nodes[i] = [first + 6 * k for k in (eh - 1, eh + ec - 1, eh + ec + eb - 1, len(secs) - 1 - eh)]
        t = np.kron(np.eye(4), _rotation(axes[i]))
        prev = (base_dofs, _slave(base[i]))
        x = 0.0
        for e, sec in enumerate(secs):
            x += sec.length_m
            if e == len(secs) - 1:
                cur = (top_dofs, _slave(top[i] - ref))
            else:
                d0 = 6 + 6 * len(nodes)
                cur = (np.arange(d0, d0 + 6), np.eye(6))
                nodes.append(base[i] + axes[i] * x)
            ke, me = beam_element(sec)
            idx = np.concatenate([prev[0], cur[0]])
            g = t @ np.block([[prev[1], np.zeros((6, 6))], [np.zeros((6, 6)), cur[1]]])
            K[np.ix_(idx, idx)] += g.T @ ke @ g
            M[np.ix_(idx, idx)] += g.T @ me @ g
            prev = cur
    M = 0.5 * (M + M.T)
    if added_top_mass is not None:
        M[:6, :6] += added_top_mass
    return FEModel(M, 0.5 * (K + K.T), n_s, ref, np.array(nodes), leg_nodes, np.asarray(axes, dtype=float))


@dataclass(frozen=True)
class LegMaps:
    """Linear maps from the structure's DOFs (x_s, n_s) and the base's (x_b, 6) to what the
    legs endure: ``stroke = stroke_s x_s`` (6,) the bellows' elongations [m] (their ends are
    interior nodes),
    ``hinge = hinge_s x_s + hinge_b x_b`` (12, 3) the bending rotation across each flexural
    hinge (its two ends' rotation difference less its twist about the leg axis) [rad],
    hinges ordered leg by leg, base hinge then top hinge."""

    stroke_s: np.ndarray  # (6, n_s)
    hinge_s: np.ndarray  # (12, 3, n_s)
    hinge_b: np.ndarray  # (12, 3, 6)


def leg_maps(fe: FEModel) -> LegMaps:
    """The :class:`LegMaps` of an FE model (the top hinge's top end is the top body, DOFs 0-5;
    the base hinge's base end is the base node)."""
    n_s = fe.n_s
    stroke_s = np.zeros((6, n_s))
    hinge_s, hinge_b = np.zeros((12, 3, n_s)), np.zeros((12, 3, 6))
    for i, (base_end, bel_lo, bel_hi, top_start) in enumerate(fe.leg_nodes):
        e = fe.leg_axes[i]
        bend = np.eye(3) - np.outer(e, e)
        stroke_s[i, bel_hi:bel_hi + 3] += e
        stroke_s[i, bel_lo:bel_lo + 3] -= e
        hinge_s[2 * i, :, base_end + 3:base_end + 6] += bend
        hinge_b[2 * i, :, 3:6] -= bend
        hinge_s[2 * i + 1, :, 3:6] += bend
        hinge_s[2 * i + 1, :, top_start + 3:top_start + 6] -= bend
    return LegMaps(stroke_s, hinge_s, hinge_b)

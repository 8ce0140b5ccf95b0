"""A base structure for system co-simulation: a shaker table on its elastic suspension.

A rigid table (mass, inertia about its centre of mass) on a suspension of six uncoupled
springs at the table's CM, reduced to its six modes in the project's modal conventions
(:mod:`mgsp_core.structure.modal`): mass-normalised shapes Phi, q'' + 2 zeta Omega q' +
Omega^2 q = Phi_i^T W_i + Phi_d^T F_d, with W_i the wrench the isolator exerts on the table
at the interface point (6,) [N, N m] and F_d the shaker's drive force at the drive point
(3,) [N]. The interface point is the isolator's base centre, the origin of the isolator's
coordinates; the table's 6-DOF motion there, x_i = Phi_i q [m, rad], is the isolator's base
motion. Coordinates and units as the rest of the project: SI, z up, [x, y, z, rx, ry, rz].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from mgsp_core.structure.geometry import point_map
from mgsp_core.validation import check_finite, check_positive, check_range, fail

__all__ = ["ShakerTable", "TableModes", "table_modes"]


@dataclass(frozen=True)
class ShakerTable:
    """A rigid shaker table on a six-spring suspension (defaults: a 30 kg head expander).

    Attributes
    ----------
    mass_kg : float
        Table mass [kg].
    inertia_kgm2 : (3,) tuple
        Principal moments of inertia about the table's CM, axes x, y, z [kg m^2].
    cm_m : (3,) tuple
        The table's CM in the isolator's coordinates (origin: the interface point) [m].
    stiffness : (6,) tuple
        Suspension stiffness at the CM, [x, y, z] [N/m] then [rx, ry, rz] [N m/rad].
    damping_ratio : float
        Modal damping ratio of every table mode [-].
    drive_m : (3,) tuple
        Point where the shaker's armature drives the table [m].
    """

    mass_kg: float = 30.0
    inertia_kgm2: tuple = (0.40, 0.40, 0.80)
    cm_m: tuple = (0.02, 0.0, -0.03)
    stiffness: tuple = (4.7e5, 5.9e5, 2.4e6, 5.7e4, 4.5e4, 2.0e4)
    damping_ratio: float = 0.02
    drive_m: tuple = (0.0, 0.0, -0.06)

    def __post_init__(self):
        check_positive("table.mass_kg", self.mass_kg)
        for name, n in (("inertia_kgm2", 3), ("cm_m", 3), ("stiffness", 6), ("drive_m", 3)):
            value = getattr(self, name)
            if len(value) != n:
                fail(f"table.{name}", value, f"must have {n} values")
            check = check_positive if name in ("inertia_kgm2", "stiffness") else check_finite
            for k, v in enumerate(value):
                check(f"table.{name}[{k}]", v)
        check_range("table.damping_ratio", self.damping_ratio, 0.0, 1.0, hi_open=True)


@dataclass(frozen=True)
class TableModes:
    """The table's modes (mass-normalised).

    Attributes
    ----------
    omega_rad_s : (n,) natural frequencies [rad/s], ascending
    damping_ratio : (n,) modal damping ratios [-]
    phi_interface : (6, n) interface-point motion per unit modal coordinate [m, rad]
    phi_drive : (3, n) drive-point translation per unit modal coordinate [m]
    """

    omega_rad_s: np.ndarray
    damping_ratio: np.ndarray
    phi_interface: np.ndarray
    phi_drive: np.ndarray

    @property
    def n_modes(self) -> int:
        return self.omega_rad_s.size

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega_rad_s / (2.0 * math.pi)

    def to_dict(self) -> dict:
        """Plain lists (what the table FMU carries in its resources as JSON)."""
        return {k: getattr(self, k).tolist() for k in ("omega_rad_s", "damping_ratio", "phi_interface",
                                                       "phi_drive")}


def rigid_map(r_m: np.ndarray) -> np.ndarray:
    """(6, 6) map from a rigid body's motion at its CM to its 6-DOF motion at a point at
    offset r (3,) [m] from the CM (translation u + theta x r, the same rotation)."""
    t = np.eye(6)
    t[:3] = point_map(r_m)
    return t


def table_modes(table: ShakerTable) -> TableModes:
    """The six modes of a :class:`ShakerTable`."""
    m = np.diag([table.mass_kg] * 3 + list(table.inertia_kgm2))
    w2, phi = eigh(np.diag(table.stiffness), m)
    cm = np.asarray(table.cm_m, float)
    return TableModes(
        omega_rad_s=np.sqrt(w2),
        damping_ratio=np.full(6, table.damping_ratio),
        phi_interface=rigid_map(-cm) @ phi,
        phi_drive=point_map(np.asarray(table.drive_m, float) - cm) @ phi,
    )

"""Design configuration: validated, typed, SI-unit dataclasses, read from and written to TOML.

Every physical field carries its unit in its name (``_m``, ``_kg``, ``_pa``, ...).
A design is a tree of frozen dataclasses; ``load_design(path)`` reads one from TOML,
``default_design()`` returns the built-in one (the paper's platform, with the geometry
found by :func:`mgsp_core.structure.isotropy.solve_design` stored so that loading needs no solve),
and ``save_design`` writes one back.  Any invalid value raises :class:`~mgsp_core.validation.InputError`
naming the field, its value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from mgsp_core.validation import (
    InputError,
    check_integer,
    check_non_negative,
    check_positive,
    check_range,
    fail,
)

__all__ = [
    "Payload",
    "TopPlatform",
    "BasePlatform",
    "Hinge",
    "Bellows",
    "Connector",
    "Leg",
    "LegGroup",
    "Geometry",
    "Structure",
    "DesignTargets",
    "Particles",
    "MIN_REPRESENTATIVE_CELLS",
    "check_cell_count",
    "Design",
    "default_design",
    "load_design",
    "save_design",
    "design_from_dict",
    "design_to_dict",
]


#: standard gravity [m/s^2]: the default gravity and the unit "g" of excitation levels
STANDARD_GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class Payload:
    """The payload: a rigid body lumped at its centre of mass (CM)."""

    mass_kg: float = 10.0
    #: inertia tensor about the CM, axes parallel to the global axes [kg m^2], 3x3
    inertia_kgm2: tuple = ((0.066, 0.0, 0.0), (0.0, 0.066, 0.0), (0.0, 0.0, 0.1230))
    #: height of the CM above the top platform's centre (its mid-plane) [m]
    cm_height_m: float = 0.05

    def __post_init__(self):
        check_positive("payload.mass_kg", self.mass_kg)
        _check_inertia("payload.inertia_kgm2", self.inertia_kgm2)
        check_non_negative("payload.cm_height_m", self.cm_height_m)
        object.__setattr__(self, "inertia_kgm2", _as_tuple3x3(self.inertia_kgm2))


def _check_all_positive(obj, section: str) -> None:
    """Every field of the dataclass `obj` must be a finite number > 0; `section` prefixes the names."""
    for f in fields(obj):
        check_positive(f"{section}.{f.name}", getattr(obj, f.name))


def _as_tuple3x3(a) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in a)


def _check_inertia(name: str, value) -> None:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        fail(name, value, "must be a 3x3 array of numbers [kg m^2]")
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        fail(name, value, "must be a finite 3x3 array [kg m^2]")
    if not np.allclose(a, a.T, rtol=1e-12, atol=0.0):
        fail(name, value, "must be symmetric")
    if np.min(np.linalg.eigvalsh(a)) <= 0.0:
        fail(name, value, "must be positive definite")


@dataclass(frozen=True)
class TopPlatform:
    """The top platform: an aluminium honeycomb sandwich disc, rigid, with the leg-joint inserts.

    Defaults: aluminium 5052 hexagonal core 3/8 in (9.525 mm) cell, 0.002 in (0.0508 mm) foil,
    10 mm core, 0.5 mm 6061 face sheets: typical catalogue values (aluminium cores come in
    1/8 to 3/8 in cells with 0.025 to 0.127 mm foil).
    The core's density follows from its geometry (double foil on the ribbon walls).
    """

    diameter_m: float = 0.32
    face_sheet_thickness_m: float = 0.0005
    face_sheet_density_kg_m3: float = 2700.0
    core_height_m: float = 0.010
    #: honeycomb cell size across flats [m]
    cell_size_m: float = 0.009525
    #: foil gauge, the thickness of a single cell wall [m]
    foil_thickness_m: float = 0.0000508
    foil_density_kg_m3: float = 2680.0
    #: diameter of the potted insert around each top joint; cells it cuts hold no particles [m]
    insert_diameter_m: float = 0.020
    #: mass of one insert with its fastener [kg]
    insert_mass_kg: float = 0.010

    def __post_init__(self):
        _check_all_positive(self, "top_platform")
        if self.cell_size_m >= self.diameter_m / 4:
            fail("top_platform.cell_size_m", self.cell_size_m,
                 f"must be < diameter_m / 4 = {self.diameter_m / 4:g} m")
        if self.foil_thickness_m >= self.cell_size_m / 10:
            fail("top_platform.foil_thickness_m", self.foil_thickness_m,
                 f"must be < cell_size_m / 10 = {self.cell_size_m / 10:g} m")

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def thickness_m(self) -> float:
        return self.core_height_m + 2.0 * self.face_sheet_thickness_m

    @property
    def core_density_kg_m3(self) -> float:
        """Smeared density of the core: 8 t / (3 sqrt(3) s) of the foil's, s the hexagon side."""
        side = self.cell_size_m / math.sqrt(3.0)
        return self.foil_density_kg_m3 * 8.0 * self.foil_thickness_m / (3.0 * math.sqrt(3.0) * side)


@dataclass(frozen=True)
class BasePlatform:
    """The base platform: rigid, its motion is the input; only its size bounds the design."""

    diameter_m: float = 0.50

    def __post_init__(self):
        check_positive("base_platform.diameter_m", self.diameter_m)


@dataclass(frozen=True)
class Hinge:
    """A flexural hinge: a short solid circular neck (Ti-6Al-4V defaults)."""

    length_m: float = 0.010
    diameter_m: float = 0.003
    youngs_modulus_pa: float = 114e9
    shear_modulus_pa: float = 44e9
    density_kg_m3: float = 4430.0
    #: bending strain at which the neck yields [-]: Ti-6Al-4V (ASTM B348 grade 5) minimum
    #: yield strength 828 MPa over 114 GPa
    yield_strain: float = 828e6 / 114e9

    def bending_strain(self, rotation_rad):
        """Surface strain [-] of the neck bent by `rotation_rad` [rad] end to end, at uniform
        curvature: rotation x diameter / (2 length)."""
        return rotation_rad * self.diameter_m / (2.0 * self.length_m)

    def __post_init__(self):
        _check_all_positive(self, "leg.hinge")


@dataclass(frozen=True)
class Bellows:
    """The metallic bellows: the leg's axial spring (stainless steel edge-welded bellows).

    The axial stiffness is set per leg group (:class:`LegGroup`); these are the rest.
    """

    length_m: float = 0.040
    #: mean convolution diameter, for the bellows' rotary inertia [m]
    mean_diameter_m: float = 0.016
    #: angular (bending) stiffness end to end [N m/rad]
    bending_stiffness_nm_per_rad: float = 5.0
    #: torsional stiffness end to end [N m/rad]
    torsional_stiffness_nm_per_rad: float = 500.0
    mass_kg: float = 0.030
    #: largest axial stroke either way [m] (assumed, an edge-welded bellows of this size; set
    #: it from the bellows' datasheet)
    stroke_limit_m: float = 0.005

    def __post_init__(self):
        _check_all_positive(self, "leg.bellows")


@dataclass(frozen=True)
class Connector:
    """A connector tube between a hinge and the bellows (aluminium 6061); its length fills the leg."""

    outer_diameter_m: float = 0.012
    inner_diameter_m: float = 0.008
    youngs_modulus_pa: float = 69e9
    shear_modulus_pa: float = 26e9
    density_kg_m3: float = 2700.0

    def __post_init__(self):
        _check_all_positive(self, "leg.connector")
        if self.inner_diameter_m >= self.outer_diameter_m:
            fail("leg.connector.inner_diameter_m", self.inner_diameter_m,
                 f"must be < outer_diameter_m = {self.outer_diameter_m:g} m")


@dataclass(frozen=True)
class Leg:
    """One leg, base to top: hinge, connector, bellows, connector, hinge."""

    hinge: Hinge = field(default_factory=Hinge)
    bellows: Bellows = field(default_factory=Bellows)
    connector: Connector = field(default_factory=Connector)


@dataclass(frozen=True)
class LegGroup:
    """Three legs 120 deg apart between one top circle and one base circle."""

    top_radius_m: float
    base_radius_m: float
    #: angle of a leg's base point from its top point, about z [rad]
    offset_rad: float
    #: angle of the group's first top point from the x axis [rad]
    rotation_rad: float
    #: axial stiffness of each bellows of the group [N/m]
    axial_stiffness_n_per_m: float

    def validate(self, name: str) -> None:
        check_positive(f"{name}.top_radius_m", self.top_radius_m)
        check_positive(f"{name}.base_radius_m", self.base_radius_m)
        check_range(f"{name}.offset_rad", self.offset_rad, -math.pi, math.pi)
        check_range(f"{name}.rotation_rad", self.rotation_rad, -2 * math.pi, 2 * math.pi)
        check_positive(f"{name}.axial_stiffness_n_per_m", self.axial_stiffness_n_per_m)


@dataclass(frozen=True)
class Geometry:
    """Joint layout: base joints in the plane z = 0, top joints in the top platform's mid-plane."""

    #: vertical distance from the base joint plane to the top joint plane [m]
    height_m: float
    groups: tuple  # two LegGroup

    def __post_init__(self):
        check_positive("geometry.height_m", self.height_m)
        if not isinstance(self.groups, tuple) or len(self.groups) != 2:
            fail("geometry.groups", self.groups, "must be exactly two leg groups")
        for i, g in enumerate(self.groups):
            if not isinstance(g, LegGroup):
                fail(f"geometry.groups[{i}]", g, "must be a leg group")
            g.validate(f"geometry.groups[{i}]")


@dataclass(frozen=True)
class Structure:
    """Finite-element discretisation and modal reduction settings."""

    #: modal damping ratio of every mode [-]; 1/600 gives a direct resonance peak of about 300
    damping_ratio: float = 1.0 / 600.0
    #: highest natural frequency kept in the reduced model [Hz]
    cutoff_hz: float = 2000.0
    elements_per_hinge: int = 2
    elements_per_connector: int = 2
    elements_per_bellows: int = 4
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2

    def __post_init__(self):
        check_range("structure.damping_ratio", self.damping_ratio, 0.0, 1.0, hi_open=True)
        check_positive("structure.cutoff_hz", self.cutoff_hz)
        for n in ("elements_per_hinge", "elements_per_connector", "elements_per_bellows"):
            check_integer(f"structure.{n}", getattr(self, n), 1, 50)
        check_non_negative("structure.gravity_m_s2", self.gravity_m_s2)


@dataclass(frozen=True)
class DesignTargets:
    """What the isotropic design solve aims at, and the bounds it keeps to."""

    target_frequency_hz: float = 30.43
    min_height_m: float = 0.06
    max_height_m: float = 0.16
    #: smallest joint radius on either platform [m]
    min_radius_m: float = 0.03
    #: clearance between a top joint and the top platform's rim [m]
    rim_margin_m: float = 0.015

    def __post_init__(self):
        _check_all_positive(self, "design")
        if self.min_height_m >= self.max_height_m:
            fail("design.min_height_m", self.min_height_m,
                 f"must be < max_height_m = {self.max_height_m:g} m")


#: largest contact overlap over the particle radius up to which the softened Hertz contact
#: is trusted [-]. At the converged modulus, 2e9 Pa, the Z cases at 25 % fill and 0.36 g
#: reach 1.4-1.7 % (measured); at 6e7 Pa, which dissipates up to 20 % off
#: (docs/studies/modulus-cells.md), overlaps are about 4 times larger (they go as E^-2/5). 5 %
#: lies between and keeps the contact radius, sqrt(R delta), below a quarter of the radius.
OVERLAP_BOUND = 0.05
#: fewest representative cells that can match the honeycomb's particle mass and inertia (one
#: cell may also stand for all, the rest of the inertia carried rigidly: see Particles)
MIN_REPRESENTATIVE_CELLS = 7


def check_cell_count(name: str, value, zero: str = "every cell") -> int:
    """`value` as a count of representative cells: an integer, 0 (meaning `zero`), 1 (one cell
    for all) or at least :data:`MIN_REPRESENTATIVE_CELLS`; else :class:`InputError` naming
    `name`."""
    k = check_integer(name, value, 0)
    if 1 < k < MIN_REPRESENTATIVE_CELLS:
        fail(name, value, f"must be 0 ({zero}), 1 (one cell for all) or >= {MIN_REPRESENTATIVE_CELLS} "
                          f"(mass and inertia matching needs them)")
    return k


@dataclass(frozen=True)
class Particles:
    """Damping particles in the honeycomb cells (steel balls; modulus softened for DEM).

    The true modulus of steel is about 200 GPa; 2 GPa keeps the Hertz contact time
    (tens of microseconds) far below the excitation periods while allowing a DEM step of
    about 3.2e-6 s (the automatic one, `time_step_s`), and is converged: shaken beds dissipate within about 5 % of 2e10 Pa
    (docs/studies/modulus-cells.md). 14 representative cells, what the paper preset's
    convergence study found enough (doubling 14 to 28 moved every peak by 3.7 % or less,
    docs/studies/convergence-paper-preset.md; X at 93 % fill: 14 and 28 cells within the
    packings' spread, docs/studies/speed-levers.md, fifteenth session); until 2026-12-24
    19, a margin that no study asked for, at 1.36 times the DEM of 14.
    """

    #: filled height / cell height, all cells alike [-]
    fill_fraction: float = 0.0
    diameter_m: float = 0.002
    density_kg_m3: float = 7800.0
    youngs_modulus_pa: float = 2.0e9
    poisson_ratio: float = 0.3
    #: coefficient of restitution particle-particle [-]
    restitution: float = 0.6
    #: coefficient of restitution particle-wall [-]
    wall_restitution: float = 0.6
    #: sliding friction coefficient particle-particle [-]
    friction: float = 0.3
    #: sliding friction coefficient particle-wall [-]
    wall_friction: float = 0.3
    #: rolling friction coefficient (CDT model); 0 switches rolling resistance off [-]
    rolling_friction: float = 0.0
    #: number of representative cells simulated; 0 simulates every cell; 1 the centre cell
    #: for all, the cells' spread inertia carried rigidly: only where the input moves every
    #: cell alike and vertically (the Z input; docs/particles.md, "Representative cells")
    representative_cells: int = 14
    #: seed of the settled packings (the particles' arrangement); the count a fill fraction
    #: gives does not depend on it (:data:`mgsp_core.particles.packing.COUNT_SEED`)
    seed: int = 0
    #: DEM time step [s]; 0 chooses it from the Hertz and Rayleigh times (0.3 of the
    #: smaller: shaken beds dissipate within their seed scatter of 0.0125 of it,
    #: docs/studies/dem-time-step.md; the energy ledger then closes to about 3e-3, and to
    #: 1e-3 and better at a step below about 0.17 of it)
    time_step_s: float = 0.0
    #: a quiet cell sleeps (moves as a rigid added mass, no contacts) while its walls
    #: accelerate less than this fraction of g downward and of the sliding or rolling
    #: friction coefficient x g sideways [-] (spheres roll: with no rolling friction only
    #: vertical motion lets a cell sleep, unless the bed is jammed and cannot roll, when the
    #: sliding friction sets the sideways limit: mgsp_core.particles.bed.sleep_limits); 0 =
    #: never (see docs/particles.md; at 0.5 the response off resonance is within 0.5 % of
    #: the full DEM's, tests/test_sleeping.py)
    sleep_fraction: float = 0.5

    def __post_init__(self):
        check_range("particles.fill_fraction", self.fill_fraction, 0.0, 0.95)
        check_positive("particles.diameter_m", self.diameter_m)
        check_positive("particles.density_kg_m3", self.density_kg_m3)
        check_positive("particles.youngs_modulus_pa", self.youngs_modulus_pa)
        check_range("particles.poisson_ratio", self.poisson_ratio, -1.0, 0.5, lo_open=True, hi_open=True)
        check_range("particles.restitution", self.restitution, 0.0, 1.0, lo_open=True)
        check_range("particles.wall_restitution", self.wall_restitution, 0.0, 1.0, lo_open=True)
        check_non_negative("particles.friction", self.friction)
        check_non_negative("particles.wall_friction", self.wall_friction)
        check_non_negative("particles.rolling_friction", self.rolling_friction)
        check_cell_count("particles.representative_cells", self.representative_cells)
        check_integer("particles.seed", self.seed, 0, 2**63 - 1)
        check_non_negative("particles.time_step_s", self.time_step_s)
        check_range("particles.sleep_fraction", self.sleep_fraction, 0.0, 1.0)


def _vector(name: str, value, shape: tuple) -> tuple:
    """`value` as nested tuples of floats of `shape`, finite; InputError naming `name` else."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        fail(name, value, f"must be an array of numbers of shape {shape}")
    if a.shape != shape or not np.all(np.isfinite(a)):
        fail(name, value, f"must be a finite array of shape {shape}")
    return tuple(map(tuple, a)) if a.ndim == 2 else tuple(float(x) for x in a)


@dataclass(frozen=True)
class Deviations:
    """How the built isolator departs from the nominal design (defaults: not at all).

    Explicit deviations, plus random ones drawn from `seed` (0 draws none) with the given
    standard deviations, added to them (:meth:`drawn`). The structural model and the FMU use
    the deviated legs, joints and payload; the isotropic design solve and the design summary
    stay nominal.
    """

    #: each leg's bellows axial stiffness is its group's times this factor [-], (6,), > 0
    leg_stiffness_factors: tuple = (1.0,) * 6
    #: displacement of each leg's top and base joint from its nominal position [m], (6, 3)
    top_joint_offsets_m: tuple = ((0.0, 0.0, 0.0),) * 6
    base_joint_offsets_m: tuple = ((0.0, 0.0, 0.0),) * 6
    #: the payload's CM from its nominal position [m], (3,)
    payload_cm_offset_m: tuple = (0.0, 0.0, 0.0)
    #: products of inertia added to the payload's inertia tensor, (Ixy, Ixz, Iyz) [kg m^2]
    payload_inertia_products_kgm2: tuple = (0.0, 0.0, 0.0)
    #: seed of the random deviations; 0 draws none
    seed: int = 0
    #: standard deviation of each leg's stiffness factor [-] (relative)
    leg_stiffness_std: float = 0.0
    #: standard deviation of each joint's offset, per axis [m]
    joint_position_std_m: float = 0.0
    #: standard deviation of the payload CM's offset, per axis [m]
    cm_offset_std_m: float = 0.0
    #: standard deviation of each product of inertia [kg m^2]
    inertia_product_std_kgm2: float = 0.0

    def __post_init__(self):
        n = "deviations."
        factors = _vector(n + "leg_stiffness_factors", self.leg_stiffness_factors, (6,))
        for i, f in enumerate(factors):
            check_positive(f"{n}leg_stiffness_factors[{i}]", f)
        object.__setattr__(self, "leg_stiffness_factors", factors)
        for name, shape in (("top_joint_offsets_m", (6, 3)), ("base_joint_offsets_m", (6, 3)),
                            ("payload_cm_offset_m", (3,)), ("payload_inertia_products_kgm2", (3,))):
            object.__setattr__(self, name, _vector(n + name, getattr(self, name), shape))
        check_integer(n + "seed", self.seed, 0)
        for name in ("leg_stiffness_std", "joint_position_std_m", "cm_offset_std_m", "inertia_product_std_kgm2"):
            check_non_negative(n + name, getattr(self, name))

    def drawn(self) -> "Deviations":
        """The explicit deviations plus this seed's random draws (normal, in field order: leg
        factors, top joints, base joints, CM, products), as explicit deviations (seed 0).
        A stiffness factor drawn at or below 0 is refused."""
        if self.seed == 0:
            return dataclasses.replace(self, leg_stiffness_std=0.0, joint_position_std_m=0.0,
                                       cm_offset_std_m=0.0, inertia_product_std_kgm2=0.0)
        rng = np.random.default_rng(self.seed)
        factors = np.array(self.leg_stiffness_factors) * (1.0 + self.leg_stiffness_std * rng.standard_normal(6))
        if np.any(factors <= 0):
            fail("deviations.leg_stiffness_std", self.leg_stiffness_std,
                 f"draws a stiffness factor <= 0 with seed {self.seed}; choose a smaller one")
        top = np.array(self.top_joint_offsets_m) + self.joint_position_std_m * rng.standard_normal((6, 3))
        base = np.array(self.base_joint_offsets_m) + self.joint_position_std_m * rng.standard_normal((6, 3))
        cm = np.array(self.payload_cm_offset_m) + self.cm_offset_std_m * rng.standard_normal(3)
        products = (np.array(self.payload_inertia_products_kgm2)
                    + self.inertia_product_std_kgm2 * rng.standard_normal(3))
        return Deviations(factors, top, base, cm, products)


@dataclass(frozen=True)
class Design:
    """A whole MGSP design. Coordinates: origin at the base platform's centre, z up."""

    geometry: Geometry
    payload: Payload = field(default_factory=Payload)
    top_platform: TopPlatform = field(default_factory=TopPlatform)
    base_platform: BasePlatform = field(default_factory=BasePlatform)
    leg: Leg = field(default_factory=Leg)
    structure: Structure = field(default_factory=Structure)
    design: DesignTargets = field(default_factory=DesignTargets)
    particles: Particles = field(default_factory=Particles)
    deviations: Deviations = field(default_factory=Deviations)

    def __post_init__(self):
        rim = self.top_platform.radius_m - 0.5 * self.top_platform.insert_diameter_m
        for i, g in enumerate(self.geometry.groups):
            if g.top_radius_m > rim:
                fail(f"geometry.groups[{i}].top_radius_m", g.top_radius_m,
                     f"must be <= top_platform radius less half an insert = {rim:g} m")
            if g.base_radius_m > self.base_platform.diameter_m / 2:
                fail(f"geometry.groups[{i}].base_radius_m", g.base_radius_m,
                     f"must be <= base_platform radius = {self.base_platform.diameter_m / 2:g} m")
        h = self.leg
        fixed = 2 * h.hinge.length_m + h.bellows.length_m
        for i, g in enumerate(self.geometry.groups):
            length = _leg_length(self.geometry.height_m, g)
            if length <= fixed + 2e-3:
                fail("geometry.height_m", self.geometry.height_m,
                     f"group {i} legs are {length:g} m long, shorter than hinges + bellows "
                      f"+ 2 mm of connectors = {fixed + 2e-3:g} m")


def _leg_length(height_m: float, g: LegGroup) -> float:
    dx = g.top_radius_m - g.base_radius_m * math.cos(g.offset_rad)
    dy = -g.base_radius_m * math.sin(g.offset_rad)
    return math.sqrt(dx * dx + dy * dy + height_m * height_m)


# ---------------------------------------------------------------------------------------
# dict / TOML conversion

_SECTIONS = {
    "payload": Payload,
    "top_platform": TopPlatform,
    "base_platform": BasePlatform,
    "structure": Structure,
    "design": DesignTargets,
    "particles": Particles,
    "deviations": Deviations,
}
_LEG_PARTS = {"hinge": Hinge, "bellows": Bellows, "connector": Connector}


def _build(cls, data: Any, name: str):
    if not isinstance(data, dict):
        fail(name, data, "must be a table")
    allowed = {f.name for f in fields(cls)}
    for key in data:
        if key not in allowed:
            raise InputError(f"{name}.{key}: unknown key; allowed keys are {sorted(allowed)}")
    if cls is Payload and "inertia_kgm2" in data:
        _check_inertia("payload.inertia_kgm2", data["inertia_kgm2"])
    try:
        return cls(**data)
    except TypeError as exc:  # a missing required key
        raise InputError(f"{name}: {exc}") from None


def design_from_dict(data: dict) -> Design:
    """Build a :class:`Design` from nested dicts (as read from TOML); missing sections take defaults."""
    if not isinstance(data, dict):
        fail("design file", data, "must be a table")
    allowed = set(_SECTIONS) | {"geometry", "leg"}
    for key in data:
        if key not in allowed:
            raise InputError(f"{key}: unknown section; allowed sections are {sorted(allowed)}")
    kwargs = {k: _build(cls, data[k], k) for k, cls in _SECTIONS.items() if k in data}
    leg = data.get("leg", {})
    if not isinstance(leg, dict):
        fail("leg", leg, "must be a table")
    for key in leg:
        if key not in _LEG_PARTS:
            raise InputError(f"leg.{key}: unknown key; allowed keys are {sorted(_LEG_PARTS)}")
    kwargs["leg"] = Leg(**{k: _build(c, leg[k], f"leg.{k}") for k, c in _LEG_PARTS.items() if k in leg})
    geo = data.get("geometry")
    if geo is None:
        raise InputError("geometry: missing section; a design needs [geometry] with two [[geometry.groups]]")
    if not isinstance(geo, dict):
        fail("geometry", geo, "must be a table")
    for key in geo:
        if key not in ("height_m", "groups"):
            raise InputError(f"geometry.{key}: unknown key; allowed keys are ['groups', 'height_m']")
    groups = geo.get("groups", [])
    if not isinstance(groups, list) or len(groups) != 2:
        fail("geometry.groups", groups, "must be exactly two [[geometry.groups]] tables")
    gs = tuple(_build(LegGroup, g, f"geometry.groups[{i}]") for i, g in enumerate(groups))
    if "height_m" not in geo:
        raise InputError("geometry.height_m: missing; the vertical joint-plane distance [m] is required")
    kwargs["geometry"] = Geometry(height_m=geo["height_m"], groups=gs)
    return Design(**kwargs)


def design_to_dict(design: Design) -> dict:
    """Nested plain dicts and lists of a design, ready for TOML or JSON."""
    def plain(obj):
        if dataclasses.is_dataclass(obj):
            return {f.name: plain(getattr(obj, f.name)) for f in fields(obj)}
        if isinstance(obj, tuple):
            return [plain(x) for x in obj]
        return obj
    return plain(design)


def load_design(path: str | Path) -> Design:
    """Read a design from a TOML file; raises :class:`InputError` on any invalid content."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"config file {str(path)!r}: cannot be read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {str(path)!r}: not valid TOML ({exc})") from None
    return design_from_dict(data)


def save_design(design: Design, path: str | Path) -> None:
    """Write a design as TOML (written to a temporary file first, so nothing is half-written)."""
    import tomli_w

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(tomli_w.dumps(design_to_dict(design)), encoding="utf-8")
    tmp.replace(path)


def default_design() -> Design:
    """The built-in design: the paper's payload on the isotropic geometry solved for it."""
    text = resources.files("mgsp_core").joinpath("default_design.toml").read_text(encoding="utf-8")
    return design_from_dict(tomllib.loads(text))

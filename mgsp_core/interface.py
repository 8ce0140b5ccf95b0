"""The model's interface to the outside: axis names, FMU variables, parameters and units.

One home for the names every layer above shares: the six axes, the FMU's input and output
variables, the FMU parameters with the design field each sets (:data:`PARAMETERS`), the
SI unit of every variable (:func:`unit_of`), and :func:`design_from_parameters`, which
turns parameter values into a validated design. The FMU slave registers its variables from
here, the FMU builder writes their units, and the harness derives its sweepable parameters
from the same table.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from mgsp_core.config import Design, default_design, load_design
from mgsp_core.validation import InputError

__all__ = ["AXES", "BASE_INPUTS", "PAYLOAD_OUTPUTS", "REACTION_OUTPUTS", "LEG_OUTPUTS", "ENERGY_OUTPUTS",
           "Parameter", "PARAMETERS",
           "CONFIG_FILE", "unit_of", "design_from_parameters"]

#: names of the six DOFs, in order: translations [m] then small rotations [rad]
AXES = ("x", "y", "z", "rx", "ry", "rz")
#: FMU inputs: base displacement, velocity, acceleration of each axis (3 x 6 names)
BASE_INPUTS = tuple(tuple(f"base_{k}{a}" for a in AXES) for k in ("", "v", "a"))
#: FMU outputs: payload CM displacement, velocity, acceleration (18 names)
PAYLOAD_OUTPUTS = tuple(f"payload_{k}{a}" for k in ("", "v", "a") for a in AXES)
#: FMU outputs: force and moment the isolator exerts on the base (6 names)
REACTION_OUTPUTS = ("base_fx", "base_fy", "base_fz", "base_mx", "base_my", "base_mz")
#: FMU outputs: what the legs endure, from equilibrium: the six bellows' elongations and the
#: largest bending rotation across a flexural hinge (7 names)
LEG_OUTPUTS = tuple(f"leg_stroke_{i}" for i in range(1, 7)) + ("flexure_rotation_max",)
#: FMU outputs for a master's energy balance (name -> the CoupledSimulator's value) [J]: the
#: structure's kinetic (absolute) plus strain energy, its modal damping's dissipation since
#: initialisation, the particles' kinetic, gravitational and contact-elastic energy
ENERGY_OUTPUTS = {
    "structure_energy": lambda sim: sim.structure_energy(),
    "structural_dissipated_energy": lambda sim: sim.structural_dissipation(),
    "particle_energy": lambda sim: sim.particle_energy(),
}
#: the FMU parameter that names a design TOML file (empty: the built-in design)
CONFIG_FILE = "config_file"


@dataclass(frozen=True)
class Parameter:
    """An FMU parameter: the design field it sets, its type and SI unit ("1": dimensionless)."""

    name: str
    section: str
    field: str
    kind: type
    unit: str


#: FMU parameters, in the order the FMU declares them
PARAMETERS = {p.name: p for p in (
    Parameter("fill_fraction", "particles", "fill_fraction", float, "1"),
    Parameter("particle_diameter", "particles", "diameter_m", float, "m"),
    Parameter("particle_density", "particles", "density_kg_m3", float, "kg/m3"),
    Parameter("particle_youngs_modulus", "particles", "youngs_modulus_pa", float, "Pa"),
    Parameter("particle_poisson_ratio", "particles", "poisson_ratio", float, "1"),
    Parameter("restitution", "particles", "restitution", float, "1"),
    Parameter("friction", "particles", "friction", float, "1"),
    Parameter("representative_cells", "particles", "representative_cells", int, "1"),
    Parameter("seed", "particles", "seed", int, "1"),
    Parameter("structural_damping_ratio", "structure", "damping_ratio", float, "1"),
    Parameter("dem_time_step", "particles", "time_step_s", float, "s"),
    Parameter("sleep_fraction", "particles", "sleep_fraction", float, "1"),
    Parameter("tolerance_seed", "deviations", "seed", int, "1"),
    Parameter("leg_stiffness_tolerance", "deviations", "leg_stiffness_std", float, "1"),
    Parameter("joint_position_tolerance", "deviations", "joint_position_std_m", float, "m"),
    Parameter("cm_offset_tolerance", "deviations", "cm_offset_std_m", float, "m"),
    Parameter("inertia_product_tolerance", "deviations", "inertia_product_std_kgm2", float, "kg.m2"),
)}

#: units of the outputs that are not motions
_OTHER_UNITS = {"base_fx": "N", "base_fy": "N", "base_fz": "N", "base_mx": "N.m", "base_my": "N.m",
                "base_mz": "N.m", "particle_dissipated_energy": "J", "particle_kinetic_energy": "J",
                **dict.fromkeys(LEG_OUTPUTS[:6], "m"), "flexure_rotation_max": "rad", "particle_overlap_max": "1",
                **dict.fromkeys(ENERGY_OUTPUTS, "J")}


def unit_of(name: str) -> str:
    """The SI unit of an FMU variable of type Real, from its name (``base_vrx`` -> ``rad/s``)."""
    if name in PARAMETERS:
        return PARAMETERS[name].unit
    if name in _OTHER_UNITS:
        return _OTHER_UNITS[name]
    prefix, _, q = name.partition("_")
    if prefix not in ("base", "payload") or not q:
        raise KeyError(f"{name!r} is not a variable of the MGSP FMU")
    kind, axis = ("", q) if q in AXES else (q[0], q[1:])
    if kind not in ("", "v", "a") or axis not in AXES:
        raise KeyError(f"{name!r} is not a variable of the MGSP FMU")
    return ("rad" if axis.startswith("r") else "m") + {"": "", "v": "/s", "a": "/s2"}[kind]


def design_from_parameters(values: dict, config_file: str = "") -> Design:
    """The design `config_file` names (default: the built-in one) with FMU parameter values
    (a subset of :data:`PARAMETERS`, SI units) applied. An invalid value raises
    :class:`~mgsp_core.validation.InputError` naming the FMU parameter, its value and its range."""
    design = load_design(config_file) if config_file else default_design()
    sections: dict = {}
    for name, value in values.items():
        if name not in PARAMETERS:
            raise InputError(f"{name}: not an FMU parameter; choose from {', '.join(PARAMETERS)}")
        p = PARAMETERS[name]
        sections.setdefault(p.section, {})[p.field] = value
    try:
        for section, fields in sections.items():
            design = dataclasses.replace(design, **{section: dataclasses.replace(getattr(design, section),
                                                                                 **fields)})
    except InputError as exc:  # name the FMU parameter, not the design field
        msg = str(exc)
        for p in PARAMETERS.values():
            msg = msg.replace(f"{p.section}.{p.field}", p.name)
        raise InputError(msg) from None
    return design

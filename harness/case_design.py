"""What a case's FMU parameter values make of the design: the design itself and its file's
digest, the representative cells it simulates, whether its bed is jammed or one layer deep,
its locked and its rolling bed's models, whether an input moves its cells alike, its DEM
step. Each is cached by the values
(in JSON) and the design file's digest, since a case asks for them several times."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

import numpy as np

from mgsp_core.interface import CONFIG_FILE, design_from_parameters
from mgsp_core.validation import fail

#: an input moves every cell alike and vertically (:func:`moves_alike`) when no cell's
#: steady motion lies further than this, relative to the largest cell motion, from the cells'
#: mean vertical motion [-] (:func:`mgsp_core.coupled.kinematics.spread_from_vertical`), over
#: ALIKE_FREQUENCIES_HZ with the modes damped at least at ALIKE_DAMPING, about what the
#: particles give (a peak of 25). The default design: Z 0.0034 (0.016 at its own damping,
#: 1/600); X, Y and the rotations 1.0. A sideways input moves the cells alike too, but a dense
#: bed's sliding depends on its packing (docs/studies/speed-levers.md, fourteenth session)
ALIKE_BOUND = 0.05
ALIKE_DAMPING = 0.02
ALIKE_FREQUENCIES_HZ = tuple(np.geomspace(1.0, 1000.0, 601))


def fmu_design(parameters: dict):
    """The design the FMU builds from these parameter values (``config_file`` included);
    :class:`~mgsp_core.validation.InputError` names a bad one."""
    values = dict(parameters)
    return design_from_parameters(values, values.pop(CONFIG_FILE, ""))


def design_file_digest(parameters: dict) -> str:
    """Short hash of the contents of the design file that ``config_file`` names in these FMU
    parameter values ('' without one): a case's result depends on the file's contents, not
    on its name, so that a case computed from an earlier version of the file is not reused
    and nothing cached for it is taken for the new one."""
    path = parameters.get(CONFIG_FILE, "")
    if not path:
        return ""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        fail(CONFIG_FILE, path, f"cannot be read ({exc.strerror}); give a design TOML file")
    return hashlib.sha256(data).hexdigest()[:12]


def simulated_cells(parameters: dict) -> int:
    """The representative cells a case with these FMU parameter values simulates (every
    cell's count for 0; 0 without particles)."""
    return _simulated_cells(json.dumps(parameters, sort_keys=True), design_file_digest(parameters))


@functools.lru_cache(maxsize=64)
def _simulated_cells(parameters_json: str, file_digest: str) -> int:
    """:func:`simulated_cells` of the FMU parameter values in JSON and the design file's
    digest (cached: a case asks for its parameters several times, and each asks for the
    design built from them)."""
    from mgsp_core.particles.honeycomb import honeycomb_layout

    design = fmu_design(json.loads(parameters_json))
    if design.particles.fill_fraction <= 0.0:
        return 0
    every = honeycomb_layout(design.top_platform, design.geometry).n_cells
    return min(design.particles.representative_cells or every, every)


def jammed(parameters: dict) -> bool:
    """Whether the settled bed of a case with these FMU parameter values is jammed
    (:attr:`mgsp_core.particles.bed.ParticleBed.jammed`: less than one particle diameter
    above it): no particle can rise over another, so a vertical input shakes the bed as a
    block whatever its packing, and one cell stands for all (measured: Z at 93 % fill,
    0.35 mm of headroom for 2 mm balls, one cell within 1.6 % of 7 on every resonant step
    over three packings, the whole case within 1.7 %; at 75 %, 2.8 mm, one cell put the peak
    up to 3 % above 7 and a step 11 % off: docs/studies/speed-levers.md, sixteenth session).
    False without particles."""
    return _bed_depth(json.dumps(parameters, sort_keys=True), design_file_digest(parameters))[0]


def monolayer(parameters: dict) -> bool:
    """Whether every sphere of the settled bed of a case with these FMU parameter values rests
    on the floor (:attr:`mgsp_core.particles.bed.ParticleBed.monolayer`: 25 % fill of the
    default design), so that shaken sideways it rolls and carries 2/7 of its mass along the
    walls (:func:`rolling_bed_model`). False without particles."""
    return _bed_depth(json.dumps(parameters, sort_keys=True), design_file_digest(parameters))[1]


@functools.lru_cache(maxsize=64)
def _bed_depth(parameters_json: str, file_digest: str) -> tuple:
    """(:func:`jammed`, :func:`monolayer`) of the FMU parameter values in JSON and the design
    file's digest (cached: the settled packing is read, or settled the first time)."""
    from mgsp_core.particles.bed import bed_from_design

    design = fmu_design(json.loads(parameters_json))
    if design.particles.fill_fraction <= 0.0:
        return False, False
    bed = bed_from_design(design, representative=1)
    return bed.jammed, bed.monolayer


def rolling_bed_model(parameters: dict) -> tuple:
    """(reduced model, reach [m], lift-off limit [m/s^2], rolling limit [m/s^2], carried mass
    (6, 6) [kg, kg m, kg m^2]) of the bed of a case with these FMU parameter values taken as a
    rolling monolayer (:func:`mgsp_core.particles.bed.rolling_bed_model`), as
    :func:`locked_bed_model` gives them for the locked bed: the sideways limit is where the
    spheres would start to slip (:func:`mgsp_core.particles.bed.rolling_limit`), the carried
    mass the bed's as the model carries it (2/7 sideways), about the model's payload CM."""
    return _rolling_bed_model(json.dumps(parameters, sort_keys=True), design_file_digest(parameters))


@functools.lru_cache(maxsize=16)
def _rolling_bed_model(parameters_json: str, file_digest: str) -> tuple:
    """:func:`rolling_bed_model` of the FMU parameter values in JSON and the design file's
    digest (cached)."""
    from mgsp_core.particles.bed import (
        ROLLING_SHARE,
        bed_from_design,
        rolling_bed_model,
        rolling_limit,
        sleep_limits,
    )

    design = fmu_design(json.loads(parameters_json))
    lift, _ = sleep_limits(design.particles, design.structure.gravity_m_s2, jammed=True)
    roll = rolling_limit(design.particles, design.structure.gravity_m_s2)
    rm = rolling_bed_model(design)
    carried = bed_from_design(design).mass_matrix(rm.ref_m, ROLLING_SHARE)
    return rm, design.top_platform.radius_m, lift, roll, carried


def locked_bed_model(parameters: dict) -> tuple:
    """(reduced model, reach [m], lift-off limit [m/s^2], sliding limit [m/s^2], carried mass
    (6, 6) [kg, kg m, kg m^2]) of the locked bed of a case with these FMU parameter values
    (:func:`mgsp_core.particles.bed.locked_bed_design` of its design, its representative
    cells): the model of :meth:`harness.presets.SweepSettings.locked` and of the steps it
    answers, the top platform's radius, the bed's downward sleep limit
    (``particles.sleep_fraction`` times g), the sideways acceleration at which a bed that
    cannot roll (:func:`jammed`) would slide (``sleep_fraction`` times the smaller of the
    particle and wall friction coefficients times g): the sleep limits of a jammed bed,
    :func:`mgsp_core.particles.bed.sleep_limits`; and the bed's particles as point masses
    about the model's payload CM."""
    return _locked_bed_model(json.dumps(parameters, sort_keys=True), design_file_digest(parameters))


@functools.lru_cache(maxsize=16)
def _locked_bed_model(parameters_json: str, file_digest: str) -> tuple:
    """:func:`locked_bed_model` of the FMU parameter values in JSON and the design file's
    digest (cached: the packing is settled or read and the structure reduced)."""
    from mgsp_core.particles.bed import bed_from_design, locked_bed_design, sleep_limits
    from mgsp_core.structure.modal import reduced_model

    design = fmu_design(json.loads(parameters_json))
    lift, slide = sleep_limits(design.particles, design.structure.gravity_m_s2, jammed=True)
    rm = reduced_model(locked_bed_design(design))
    return rm, design.top_platform.radius_m, lift, slide, bed_from_design(design).mass_matrix(rm.ref_m)


def moves_alike(parameters: dict, axis: str) -> bool:
    """Whether a base input along `axis` moves every cell of the design of these FMU
    parameter values alike and vertically (within :data:`ALIKE_BOUND`; the fill fraction
    does not enter)."""
    structural = {k: v for k, v in parameters.items() if k != "fill_fraction"}
    return _alike(json.dumps(structural, sort_keys=True), design_file_digest(parameters), axis)


@functools.lru_cache(maxsize=64)
def _alike(parameters_json: str, file_digest: str, axis: str) -> bool:
    """:func:`moves_alike` of the FMU parameter values in JSON and the design file's digest
    (cached)."""
    from mgsp_core.coupled.kinematics import spread_from_vertical

    design = fmu_design(json.loads(parameters_json))
    return spread_from_vertical(design, axis, ALIKE_FREQUENCIES_HZ, ALIKE_DAMPING) <= ALIKE_BOUND


def auto_dem_time_step(parameters: dict) -> float:
    """The DEM time step [s] the FMU uses with these parameter values (set or automatic)."""
    from mgsp_core.particles.bed import choose_time_step

    return choose_time_step(fmu_design(parameters).particles).time_step_s

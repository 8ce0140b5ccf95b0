"""The model's interface: FMU variable units, parameters applied to a design, one input error."""

import subprocess
import sys

import pytest

from harness.cli import main
from mgsp_core.interface import (
    BASE_INPUTS,
    PARAMETERS,
    PAYLOAD_OUTPUTS,
    REACTION_OUTPUTS,
    design_from_parameters,
    unit_of,
)
from mgsp_core.validation import InputError


@pytest.mark.parametrize("name,unit", [
    ("base_x", "m"), ("base_vrx", "rad/s"), ("base_az", "m/s2"), ("base_arz", "rad/s2"),
    ("payload_ry", "rad"), ("payload_vy", "m/s"), ("base_fx", "N"), ("base_mz", "N.m"),
    ("particle_dissipated_energy", "J"), ("fill_fraction", "1"), ("particle_youngs_modulus", "Pa"),
    ("particle_density", "kg/m3"), ("dem_time_step", "s"), ("leg_stroke_3", "m"),
    ("flexure_rotation_max", "rad"),
])
def test_units_of_variables(name, unit):
    assert unit_of(name) == unit


def test_every_real_variable_has_a_unit_and_unknown_names_are_refused():
    names = [n for row in BASE_INPUTS for n in row] + list(PAYLOAD_OUTPUTS) + list(REACTION_OUTPUTS)
    assert len(set(names)) == 42
    for n in names + [p.name for p in PARAMETERS.values()]:
        assert unit_of(n)
    for bad in ("base_q", "payload_vw", "speed"):
        with pytest.raises(KeyError, match=bad):
            unit_of(bad)


def test_parameters_set_their_design_fields(design):
    d = design_from_parameters({"restitution": 0.8, "structural_damping_ratio": 0.01, "seed": 3})
    assert d.particles.restitution == 0.8 and d.particles.seed == 3
    assert d.structure.damping_ratio == 0.01
    assert d.particles.friction == design.particles.friction


@pytest.mark.parametrize("values,message", [
    ({"restitution": 1.5}, "restitution = 1.5: must lie in (0, 1]"),
    ({"representative_cells": 3}, "representative_cells = 3: must be 0 (every cell), 1 (one cell for all) or >= 7"),
    ({"particle_diameter": -1e-3}, "particle_diameter = -0.001: must be > 0"),
    ({"stiffness": 1.0}, "stiffness: not an FMU parameter"),
])
def test_bad_parameter_values_name_the_parameter(values, message):
    with pytest.raises(InputError) as err:
        design_from_parameters(values)
    assert message in str(err.value)


@pytest.mark.parametrize("option,message", [
    ("restitution=1.5", "restitution = 1.5: must lie in (0, 1]"),
    ("representative_cells=3", "representative_cells = 3: must be 0"),
    ("particle_youngs_modulus=-2e9", "particle_youngs_modulus = -2000000000.0: must be > 0"),
])
def test_sweep_refuses_a_bad_parameter_value_before_any_case(option, message, tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path), "--set", option]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err, err
    assert not (tmp_path / "cases").exists()


def test_sweep_refuses_a_bad_grid_value(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path), "--grid", "friction=0.3,-0.1"]) == 2
    assert "friction = -0.1: must be >= 0" in capsys.readouterr().err


def test_the_simulator_needs_no_python_control():
    """The FMU's import path (the coupled simulator, without particles) pulls in no python-control."""
    code = ("import sys\n"
            "from mgsp_core.config import default_design\n"
            "from mgsp_core.coupled.simulator import CoupledSimulator\n"
            "CoupledSimulator(default_design())\n"
            "print(sorted(m for m in ('control', 'harness', 'matplotlib', 'xarray') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout

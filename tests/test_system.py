"""The system co-simulation: the MGSP FMU on the shaker-table FMU, driven by the shaker-drive
FMU, two-way coupled through libcosim from the shipped SSP file (examples/system).

At zero fill the co-simulated system equals python-control's interconnection of the same
linear models in steady state; with particles the work the table does on the isolator (from
the signals the master exchanges) equals the isolator's stored plus dissipated energy."""

import dataclasses
import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import fit

from harness.cli import main
from harness.system import prepare_system, run_system
from mgsp_core.structure.linear import coupled_system, frequency_response
from mgsp_core.structure.modal import reduced_model
from mgsp_core.structure.table import ShakerTable, table_modes
from mgsp_core.validation import InputError

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.fmu

#: outputs compared with python-control: name, (record, row) in the run, row in coupled_system
COMPARED = {"payload_z": ("payload", 2, 2), "payload_ry": ("payload", 4, 4),
            "reaction_fz": ("reaction", 2, 20), "reaction_my": ("reaction", 4, 22),
            "table_z": ("table", 2, 26), "table_ry": ("table", 4, 28)}


@pytest.fixture(scope="module")
def ssd(tmp_path_factory):
    out = tmp_path_factory.mktemp("system")
    return prepare_system(ROOT / "examples" / "system", out, cache_dir=out / "cache")


def test_coupled_model_static_limit():
    """At low frequency the isolator rides rigidly and adds no force: the coupled system's
    interface displacement per unit drive force is the table's static compliance
    Phi_i Omega^-2 Phi_d^T (here at 0.01 Hz, far below the first mode at ~16 Hz)."""
    tm = table_modes(ShakerTable())
    h = frequency_response(coupled_system(reduced_model(_design()), tm), [0.01])[24:30, :, 0]  # table x..rz
    static = tm.phi_interface @ np.diag(tm.omega_rad_s**-2) @ tm.phi_drive.T
    np.testing.assert_allclose(h.real, static, rtol=1e-3, atol=1e-3 * np.abs(static).max(),
                               err_msg="static interface compliance")


def test_table_refuses_bad_values_and_its_fmus_validate(ssd):
    with pytest.raises(InputError, match=r"table\.mass_kg = -1\.0: must be > 0"):
        ShakerTable(mass_kg=-1.0)
    with pytest.raises(InputError, match=r"table\.stiffness = \(1\.0,\): must have 6 values"):
        ShakerTable(stiffness=(1.0,))
    from fmpy.validation import validate_fmu

    for name in ("ShakerTable.fmu", "ShakerDrive.fmu"):
        assert validate_fmu(str(ssd.parent / name)) == [], name


def _design(damping_ratio=None):
    from mgsp_core.config import default_design

    d = default_design()
    if damping_ratio is None:
        return d
    return dataclasses.replace(d, structure=dataclasses.replace(d.structure, damping_ratio=damping_ratio))


@functools.cache
def _coupled(zeta):
    """python-control's interconnection of the table and the isolator (damping ratio zeta) and
    its natural frequencies [Hz]."""
    sys_ = coupled_system(reduced_model(_design(zeta)), table_modes(ShakerTable()))
    ev = np.linalg.eigvals(sys_.A)
    return sys_, np.abs(ev[ev.imag > 0]) / (2 * math.pi)


def _coupled_mode_hz(near_hz, zeta):
    """The coupled system's natural frequency nearest `near_hz` [Hz]."""
    f = _coupled(zeta)[1]
    return float(f[np.argmin(np.abs(f - near_hz))])


ZETA = 0.02  # isolator damping for the steady-state comparison (a short settling time)


@pytest.mark.parametrize("which", ["below", "coupled isolator mode", "coupled table mode"])
def test_zero_fill_steady_state_equals_python_control(ssd, which):
    """Drive 20 N vertical sine at 10 Hz and at the two vertical coupled modes (~27 Hz, ~50 Hz);
    fit the last 0.5 s of 2.5 s (raised-cosine onset 0.5 s; the slowest of these modes decays
    with e^(-t/0.4 s)); the complex amplitude of every compared output is within 1 % of
    python-control's interconnection of the same linear models."""
    f_hz = {"below": 10.0, "coupled isolator mode": _coupled_mode_hz(27.0, ZETA),
            "coupled table mode": _coupled_mode_hz(50.0, ZETA)}[which]
    amp, stop, h = 20.0, 2.5, 1e-4
    run = run_system(ssd, stop, h, {"mgsp.fill_fraction": 0.0, "mgsp.structural_damping_ratio": ZETA,
                                    "drive.amplitude_z": amp, "drive.frequency": f_hz, "drive.ramp_time": 0.5})
    ref = amp * frequency_response(_coupled(ZETA)[0], [f_hz])[:, 2, 0]
    window = run.time > stop - 0.5
    for name, (record, row, ref_row) in COMPARED.items():
        a, ph = fit(run.time[window], getattr(run, record)[row][window], f_hz)
        got = a * np.exp(1j * ph)  # y = a sin(wt + ph) = Im(a e^{j ph} e^{jwt})
        err = abs(got / ref[ref_row] - 1.0)
        assert err < 0.01, f"{name} at {f_hz:.2f} Hz: complex amplitude off by {100 * err:.2f} %"


def test_interface_energy_balance_with_particles(ssd):
    """25 % fill, 7 representative cells, a 1000 N drive at the coupled isolator mode from t = 0
    for 0.05 s: the work the table does on the isolator, from the signals the master exchanges
    (trapezoidal rule on the communication points, plus the work of the particles' weight,
    which the FMU's reaction leaves out), equals the isolator's stored plus dissipated energy
    within 1e-3 of the largest work at every communication point. The stored and dissipated
    energy come from the coupled simulator replaying the FMU's inputs in this process; the
    replay reproduces the FMU's reaction and particle dissipation."""
    from mgsp_core.coupled.simulator import CoupledSimulator
    from mgsp_core.interface import design_from_parameters

    params = {"fill_fraction": 0.25, "representative_cells": 7}
    h = 5e-5
    run = run_system(ssd, 0.05, h, {**{f"mgsp.{k}": v for k, v in params.items()}, "drive.amplitude_z": 1000.0,
                                    "drive.frequency": _coupled_mode_hz(27.0, 1 / 600), "drive.ramp_time": 0.0})
    sim = CoupledSimulator(design_from_parameters(params))
    n = run.time.size - 1
    energy = np.zeros(n + 1)  # stored (from the start) + dissipated [J]
    reaction = np.zeros((6, n + 1))
    for k in range(n):
        reaction[:, k + 1] = sim.step(h, run.table[:, k].reshape(3, 6))[18:24]
        led = sim.energy_ledger()
        energy[k + 1] = (led["structural_dissipation_j"] + led["particle_dissipation_j"]
                         + led["structure_energy_change_j"] + led["particle_energy_change_j"])
    scale = np.abs(run.reaction).max()
    np.testing.assert_allclose(reaction, run.reaction, rtol=0, atol=1e-6 * scale,
                               err_msg="replayed reaction differs from the FMU's")
    np.testing.assert_allclose(run.particle_dissipated_energy[-1], led["particle_dissipation_j"], rtol=1e-6,
                               err_msg="FMU output particle_dissipated_energy differs from the replay")
    static = sim.rm.rigid_top.T @ sim.wrench_eq  # the particles' weight on the base, about its centre
    work = run.interface_work - static @ (run.table[:6] - run.table[:6, :1])
    assert led["particle_dissipation_j"] > 0.01 * work[-1], "particles dissipate a visible share"
    residual = np.abs(work - energy).max() / np.abs(work).max()
    assert residual < 1e-3, f"interface energy balance: residual {residual:.2e} of the largest work"


def test_cli_system_writes_plot_and_csv(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["system", str(ROOT / "examples" / "system"), "--out", str(out), "--stop-time", "0.02",
                 "--set", "mgsp.fill_fraction=0", "--cache", str(tmp_path / "cache")]) == 0
    assert "work done by the table" in capsys.readouterr().out
    for name in ("system.png", "system.csv", "SystemStructure.ssd", "MGSP.fmu", "ShakerTable.fmu",
                 "ShakerDrive.fmu"):
        assert (out / name).is_file(), name
    header = (out / "system.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and "interface_power_w" in header and "payload_az_m_s2" in header


def test_cli_system_errors(ssd, tmp_path, capsys, monkeypatch):
    assert main(["system", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "SystemStructure.ssd" in capsys.readouterr().err
    assert main(["system", "--set", "drive.frequency", "--out", str(tmp_path / "o")]) == 2
    assert "COMPONENT.NAME=VALUE" in capsys.readouterr().err
    with pytest.raises(InputError, match=r"fill_fraction = 1\.5"):  # refused before libcosim ends the process
        run_system(ssd, 0.01, 1e-4, {"mgsp.fill_fraction": 1.5})
    with pytest.raises(InputError, match=r"table\.extrapolation = 2"):
        run_system(ssd, 0.01, 1e-4, {"table.extrapolation": 2})
    monkeypatch.setitem(sys.modules, "libcosimpy", None)  # as if not installed
    assert main(["system", "--out", str(tmp_path / "o")]) == 1
    assert "pip install 'mgsp[system]'" in capsys.readouterr().err
    with pytest.raises(ImportError, match=r"pip install 'mgsp\[system\]'"):
        run_system(ssd, 0.01, 1e-4)

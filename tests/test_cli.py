"""The mgsp command line: the design JSON contract, linear-frf outputs, bad options."""

import csv
import json

import numpy as np
import pytest

from harness.cli import main


def test_design_json_contract(capsys):
    assert main(["design", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    for body in ("payload", "suspended"):
        assert set(s[body]) >= {"mass_kg", "inertia_kgm2", "cm_m"}
        assert np.array(s[body]["inertia_kgm2"]).shape == (3, 3)
    assert s["payload"]["mass_kg"] == 10.0
    assert len(s["legs"]) == 6
    for leg in s["legs"]:
        assert len(leg["top_m"]) == 3 and len(leg["base_m"]) == 3 and leg["axial_stiffness_n_per_m"] > 0
        assert leg["base_m"][2] == 0.0 and leg["top_m"][2] > 0.0
    assert len(s["natural_frequencies_hz"]["ideal"]) == 6
    assert len(s["natural_frequencies_hz"]["fe"]) >= 6
    assert s["dii"]["fe"] <= 1.02
    assert s["suspended"]["mass_kg"] > s["payload"]["mass_kg"]


def test_design_text_reports_the_summary(capsys, design):
    """The text report carries the summary's numbers (to their printed precision)."""
    from mgsp_core.structure.summary import design_summary

    assert main(["design"]) == 0
    lines = capsys.readouterr().out.splitlines()
    s = design_summary(design)
    freq_lines = [line for line in lines if "natural frequencies [Hz]:" in line]
    assert len(freq_lines) == 2
    for line, model in zip(freq_lines, ("ideal", "fe")):
        printed = [float(x) for x in line.split(":", 1)[1].split(",")]
        np.testing.assert_allclose(printed, s["natural_frequencies_hz"][model], rtol=0, atol=5e-4)
    dii = [float(line.rsplit("=", 1)[1]) for line in lines if "DII =" in line]
    np.testing.assert_allclose(dii, [s["dii"]["ideal"], s["dii"]["fe"]], rtol=0, atol=5e-6)
    modes = [line for line in lines if line.strip().startswith("mode ")]
    assert [m.split(":", 1)[1].strip() for m in modes] == s["modes"]["ideal"] + s["modes"]["fe"]
    height = [line for line in lines if "platform separation H" in line][0]
    assert float(height.split("=")[1].split()[0]) == pytest.approx(design.geometry.height_m * 1e3, abs=5e-4)
    for i, grp in enumerate(design.geometry.groups):
        row = [line for line in lines if line.strip().startswith(f"group {i}:")][0]
        assert f"top radius {grp.top_radius_m * 1e3:.3f} mm" in row
        assert f"{grp.axial_stiffness_n_per_m / 1e3:.3f} kN/m" in row


def test_design_solve_and_save(tmp_path, capsys):
    path = tmp_path / "solved.toml"
    assert main(["design", "--solve", "--save", str(path), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["dii"]["fe"] <= 1.02
    assert main(["design", "--config", str(path), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["natural_frequencies_hz"] == s["natural_frequencies_hz"]


def test_linear_frf_writes_csv_and_png(tmp_path):
    assert main(["linear-frf", "--input", "z", "--out", str(tmp_path), "--points", "200"]) == 0
    rows = list(csv.reader(open(tmp_path / "linear_frf_z.csv")))
    assert rows[0][:3] == ["freq_hz", "x_mag", "x_phase_deg"] and len(rows[0]) == 13
    data = np.array(rows[1:], float)
    assert data.shape == (200, 13)
    assert data[0, 0] == pytest.approx(5.0) and data[-1, 0] == pytest.approx(300.0)
    assert data[:, 5].max() > 30, "Z/Z resonance visible"
    assert (tmp_path / "linear_frf_z.png").stat().st_size > 10_000


def test_bad_options(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["linear-frf", "--input", "w", "--out", str(tmp_path)])
    assert "invalid choice: 'w'" in capsys.readouterr().err
    assert main(["linear-frf", "--input", "x", "--fmin", "50", "--fmax", "10", "--out", str(tmp_path)]) == 2
    assert "--fmin = 50.0: need 0 < fmin < fmax = 10 Hz" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[payload]\nmass_kg = -3.0\n")
    assert main(["design", "--config", str(bad)]) == 2
    assert "payload.mass_kg = -3.0: must be > 0" in capsys.readouterr().err

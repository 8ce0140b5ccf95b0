"""The convergence study: its variants change one setting each, its table judges them, and
``mgsp convergence`` runs end to end (on a tiny zero-fill case)."""

import dataclasses

import numpy as np
import pytest
import xarray as xr

from harness.case_design import auto_dem_time_step
from harness.cli import main
from harness.convergence import VARIANTS, convergence_table, variant_settings
from harness.presets import PAPER, QUICK, SweepSettings
from harness.results import assemble, peak_amplification
from harness.sweep import run_sweep
from mgsp_core.config import default_design
from mgsp_core.particles.bed import choose_time_step


@pytest.mark.parametrize("base", [PAPER, QUICK], ids=["paper", "quick"])
def test_each_variant_changes_one_setting(base):
    base = base.validated()
    v = variant_settings(base)
    assert set(v) == {"base", *VARIANTS}
    assert v["base"] == base
    cells = base.parameters.get("representative_cells", 19)
    p = default_design().particles
    modulus = base.parameters.get("particle_youngs_modulus", p.youngs_modulus_pa)
    dt = choose_time_step(dataclasses.replace(p, youngs_modulus_pa=modulus)).time_step_s
    assert auto_dem_time_step(base.parameters) == dt
    if base.excitation == "swept":
        duration = {"sweep_duration_s": 2 * base.sweep_duration_s}
    else:
        duration = {"settle_tolerance": base.settle_tolerance / 2, "max_dwell_s": 2 * base.max_dwell_s}
    expected = {
        "cells_x2": {"parameters": {**base.parameters, "representative_cells": 2 * cells},
                     **({"alike_cells": 0} if base.alike_cells else {})},
        "dem_dt_half": {"parameters": {**base.parameters, "dem_time_step": 0.5 * dt}},
        "step_half": {"output_interval_s": 0.5 * base.output_interval_s,
                      **({"step_fh": 0.5 * base.step_fh} if base.excitation == "stepped" else {})},
        "modulus_half": {"parameters": {**base.parameters, "particle_youngs_modulus": 0.5 * modulus}},
        "modulus_x2": {"parameters": {**base.parameters, "particle_youngs_modulus": 2 * modulus}},
        "modulus_x10": {"parameters": {**base.parameters, "particle_youngs_modulus": 10 * modulus}},
        "duration_x2": duration,
        "seed_plus_1": {"parameters": {**base.parameters, "seed": 1}},
    }
    for name, fields in expected.items():
        s = v[name]
        for field, value in fields.items():
            assert getattr(s, field) == value, (name, field)
        changed = {f.name for f in dataclasses.fields(s)
                   if getattr(s, f.name) != getattr(base, f.name)} - {"preset"}
        assert changed == set(fields), f"{name} changes {changed}"
        assert s.digest() != base.digest(), f"{name} would reuse the base cases"


def _peaks(values):
    """A fake study result: values[variant] = [[peak per input] per fill]."""
    names = list(values)
    return xr.Dataset(
        {"peak": (("variant", "fill", "input"), np.array([values[n] for n in names], float)),
         "peak_frequency_hz": (("variant", "fill", "input"), np.full((len(names), 2, 1), 30.0)),
         "wall_time_s": (("variant",), np.ones(len(names)))},
        coords={"variant": names, "fill": [0.0, 0.5], "input": ["z"]})


def test_table_judges_changes_with_particles_only():
    ok = convergence_table(_peaks({"base": [[300.0], [10.0]], "modulus_x2": [[150.0], [10.4]]}))
    assert "+4.0 %" in ok and "-50.0 %" in ok
    assert "fidelity variants: 4.0 %" in ok and "criterion < 5 %: met" in ok
    bad = convergence_table(_peaks({"base": [[300.0], [10.0]], "cells_x2": [[300.0], [9.4]],
                                    "seed_plus_1": [[300.0], [11.0]]}))
    assert "-6.0 % **>**" in bad and "NOT met" in bad
    assert "fidelity variants: 6.0 %" in bad, "the seed is a reference, not a fidelity change"
    assert "another packing seed alone: 10.0 %" in bad
    assert "‡" not in bad


def test_table_marks_a_peak_whose_step_did_not_settle():
    res = _peaks({"base": [[300.0], [10.0]], "duration_x2": [[300.0], [10.2]]})
    res["peak_settled"] = (("variant", "fill", "input"), np.array([[[False], [True]], [[False], [False]]]))
    text = convergence_table(res)
    assert "| 50 % | Z/Z | 10 @ 30.0 Hz | +2.0 %‡ |" in text, "only the unsettled particle run is marked"
    assert "did not settle within the longest dwell" in text


def test_cli_rejects_unknown_variant(capsys, tmp_path):
    assert main(["convergence", "--variants", "cells_x3", "--out", str(tmp_path)]) == 2
    assert "unknown cells_x3" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.fmu
def test_convergence_command_end_to_end(tmp_path, capsys):
    """Zero fill, one variant: the base peak is the base sweep's own peak, files written."""
    out, cache = tmp_path / "conv", tmp_path / "cache"
    argv = ["convergence", "--preset", "quick", "--fills", "0", "--inputs", "z", "--f-start", "5",
            "--f-end", "100", "--duration", "0.4", "--tail", "0.1", "--jobs", "1",
            "--variants", "duration_x2", "--no-progress", "--out", str(out), "--cache", str(cache)]
    assert main(argv) == 0
    assert "doubled" in capsys.readouterr().out
    res = xr.open_dataset(out / "convergence.nc", engine="scipy")
    assert list(res["variant"].values) == ["base", "duration_x2"]
    base = SweepSettings(**{**dataclasses.asdict(QUICK), "fills": (0.0,), "inputs": ("z",), "f_start": 5.0,
                            "f_end": 100.0, "sweep_duration_s": 0.4, "tail_s": 0.1, "jobs": 1}).validated()
    computed = []
    ds = assemble(run_sweep(base, out / "base", cache_dir=cache, progress=False,
                            on_case_done=lambda c, r: computed.append(c)), base)
    assert computed == [], "the study's base run is an ordinary, resumable sweep"
    peak = float(peak_amplification(ds)[0].sel(fill=0.0, input="z", output="z"))
    assert float(res["peak"].sel(variant="base", fill=0.0, input="z")) == peak
    assert (out / "convergence.md").read_text().startswith("# Convergence of the quick preset")

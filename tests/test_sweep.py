"""The sweep harness: CLI validation, presets and overrides, the zero-fill sweep against
python-control, interrupt-and-resume, local processes and a dask LocalCluster."""

import csv
import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import control
import numpy as np
import pytest

from harness import presets
from harness.case_design import fmu_design, jammed, locked_bed_model
from harness.cli import main
from harness.excitation import linear_sweep
from harness.frf import estimate_frf
from harness.presets import PAPER, QUICK, STEP_FH, SweepSettings, apply_overrides, load_toml, parse_assignment
from harness.results import UFF58_ONE_POINT_NOTE, assemble, summary_table
from harness.stepped import LINE_SEPARATION_CYCLES
from harness.sweep import Case, cases, run_sweep
from mgsp_core.interface import AXES
from mgsp_core.structure.modal import modal_transmissibility
from mgsp_core.validation import InputError

#: two tiny zero-fill cases (coarse step, short sweep) for the resume and cluster tests
TINY = SweepSettings(preset="tiny", fills=(0.0,), inputs=("z", "rx"), f_start=5.0, f_end=100.0,
                     sweep_duration_s=0.4, tail_s=0.1, output_interval_s=1e-4, jobs=1).validated()


# ---------------------------------------------------------------- CLI and settings

@pytest.mark.parametrize("argv,message", [
    (["--inputs", "z,q"], "input axis = 'q': choose from x, y, z, rx, ry, rz"),
    (["--fills", "0,0.25,0.97"], "fill fraction = 0.97: must lie in [0, 0.95]"),
    (["--fills", "-0.1"], "fill fraction = -0.1: must lie in [0, 0.95]"),
    (["--f-end", "30000"],
     "f_end = 30000.0: must be below the Nyquist frequency 5000 Hz of the output interval"),
    (["--output-interval", "2e-2"], "f_end = 60.0: must be below the Nyquist frequency 25 Hz"),
    (["--set", "bogus=1"], "unknown setting 'bogus'"),
    (["--grid", "fill_fraction=0.1,0.2"], "sweep fill fractions with 'fills'"),
    (["--set", "representative_cells=2.5"], "representative_cells = 2.5: must be int"),
    (["--preset", "paper", "--frequencies", "10,30000"],
     "step frequency = 30000.0: must be below the Nyquist frequency 25000 Hz"),
    (["--excitation", "stepped", "--settle", "0"], "settle_s = 0.0: must be > 0"),
    (["--preset", "paper", "--set", "step_fh=-1e-3"], "step_fh = -0.001: must lie in (0, 0.5)"),
    (["--preset", "paper", "--set", "step_fh=0.5"], "step_fh = 0.5: must lie in (0, 0.5)"),
    (["--step-runs", "2"], "step_runs = 2: must be 1 for a swept sine"),
    (["--preset", "paper", "--frequencies", "10,20", "--step-runs", "3"],
     "step_runs = 3: must be at most the number of steps, 2"),
    (["--preset", "paper", "--step-runs", "2", "--peak-resolution", "0.1"],
     "step_runs = 2: must be 1 with peak_resolution_hz > 0"),
    (["--preset", "paper", "--step-runs", "0"], "step_runs = 0: must be an integer in [1, inf]"),
    (["--direction", "down"], "direction = 'down': must be 'up' for a swept sine"),
    (["--preset", "paper", "--set", "alike_cells=3"], "alike_cells = 3: must be 0 (each case its own count), 1"),
    (["--preset", "paper", "--set", "alike_cells=-1"], "alike_cells = -1: must be an integer in [0, inf]"),
    (["--preset", "paper", "--set", "alike_cells=1.5"], "alike_cells = 1.5: must be an integer"),
    (["--preset", "paper", "--set", "direction=sideways"], "direction = 'sideways': choose from up, down"),
])
def test_cli_rejects_bad_options(argv, message, capsys, tmp_path):
    assert main(["sweep", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "cases").exists(), "a refused sweep must not start"


@pytest.mark.parametrize("preset", [QUICK, PAPER], ids=["quick", "paper"])
def test_communication_step_is_whole_dem_steps(preset):
    """With particles a case's communication step is the longest whole number of the FMU's own
    DEM steps within output_interval_s, and the coupled step then runs exactly that many at the
    DEM's own step; at zero fill it is output_interval_s."""
    import math

    from harness.case_design import fmu_design
    from harness.sweep import Case
    from mgsp_core.particles.bed import bed_from_design

    s = preset.validated()
    assert s.communication_step(Case("z", 0.0).parameters(s)) == s.output_interval_s
    params = Case("z", 0.25).parameters(s)
    h = s.communication_step(params)
    dt = bed_from_design(fmu_design(params)).dt  # the step the FMU's DEM takes
    n = math.ceil(h / dt - 1e-9)  # the coupled step's count (CoupledSimulator.substeps)
    assert n >= 1 and h == pytest.approx(n * dt, rel=1e-12)
    assert h <= s.output_interval_s < h + dt
    assert math.ceil(s.output_interval_s / dt - 1e-9) == n + 1, "output_interval_s itself takes a shorter DEM step"


def test_a_stepped_case_lengthens_its_communication_step_below_the_top_steps():
    """A step at f runs at the longer of output_interval_s and STEP_FH / f, at most MAX_STEP_S,
    in the longest whole number of DEM steps within it with particles: at the paper preset's
    steps f h stays within STEP_FH (60 Hz and below: 30 DEM steps, MAX_STEP_S's whole number)."""
    import math

    from harness.case_design import fmu_design
    from harness.presets import MAX_STEP_S
    from harness.sweep import Case
    from mgsp_core.particles.bed import bed_from_design

    s = PAPER.validated()
    bare = Case("z", 0.0).parameters(s)
    assert s.output_interval_s == STEP_FH / 300.0
    for f, h in ((300.0, STEP_FH / 300.0), (100.0, STEP_FH / 100.0), (30.0, MAX_STEP_S), (10.0, MAX_STEP_S)):
        assert s.communication_step(bare, f) == pytest.approx(h, rel=1e-15), f
    params = Case("z", 0.93).parameters(s)
    dt = bed_from_design(fmu_design(params)).dt
    top = s.communication_step(params)
    for f in s.frequencies_hz:
        h = s.communication_step(params, f)
        n = math.ceil(h / dt - 1e-9)
        assert h == pytest.approx(n * dt, rel=1e-12), "whole DEM steps"
        assert h >= top and (f * h <= STEP_FH * (1 + 1e-12) or h == top) and h <= MAX_STEP_S
        assert h + dt > min(max(s.output_interval_s, STEP_FH / f), MAX_STEP_S), "the longest within"
    assert s.communication_step(params, 30.0) == pytest.approx(30 * dt, rel=1e-12)


def test_cli_rejects_unknown_preset(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--preset", "fast"])
    assert "invalid choice: 'fast'" in capsys.readouterr().err


def test_presets_are_valid_and_paper_grid():
    for s in (QUICK, PAPER):
        v = s.validated()
        assert v.fills == (0.0, 0.25, 0.5, 0.75, 0.93)
        assert v.inputs == ("x", "z", "rx", "rz")
        lo, hi = v.band_hz
        assert 5.0 <= lo < 30.0 < hi <= 300.0, "the band holds the suspension modes"
        # the highest frequency's f h within 6e-3: |H| within 0.5 % there (docs/studies/step-size.md)
        assert hi * v.output_interval_s <= 6e-3 * (1 + 1e-12)
        assert len(cases(v)) == 20
    assert QUICK.digest() != PAPER.digest()
    assert PAPER.band_hz == (5.0, 300.0), "the paper's band"
    assert PAPER.excitation == "stepped" and QUICK.excitation == "swept"
    steps = np.array(PAPER.frequencies_hz)
    assert np.diff(steps[(steps >= 25) & (steps <= 31.5)]).max() <= 0.5, "0.5 Hz over the modes"
    settle, measure = PAPER.step_cycles()
    assert (settle >= 3).all() and (measure >= 3).all()
    assert np.all(settle >= np.floor(PAPER.settle_s * steps)), "settle time rounded up to cycles"


def test_overrides_toml_then_command_line(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('fills = [0.0, 0.5]\ninputs = ["z"]\nsweep_duration_s = 2.0\n'
                   '[parameters]\nrestitution = 0.8\n[grid]\nseed = [1, 2]\n')
    s = apply_overrides(QUICK, load_toml(cfg))
    s = apply_overrides(s, dict([parse_assignment("representative_cells=19"),
                                 parse_assignment("tail_s=0.5")])).validated()
    assert s.fills == (0.0, 0.5) and s.inputs == ("z",) and s.sweep_duration_s == 2.0
    assert s.parameters == {"representative_cells": 19, "particle_youngs_modulus": 6e7,
                            "restitution": 0.8}
    assert s.grid == {"seed": (1, 2)} and s.tail_s == 0.5
    assert [c.name() for c in cases(s)] == ["z_fill0.0000_seed1", "z_fill0.5000_seed1",
                                            "z_fill0.0000_seed2", "z_fill0.5000_seed2"]
    assert main(["sweep", "--dry-run", "--config", str(cfg), "--set", "friction=0.1"]) == 0
    assert "'friction': 0.1" in capsys.readouterr().out


def test_digest_ignores_grid_but_not_physics():
    assert dataclasses.replace(TINY, fills=(0.0, 0.5)).digest() == TINY.digest()
    assert dataclasses.replace(TINY, amplitude_m=2e-5).digest() != TINY.digest()
    # a seed other than 0 has held seed 0's particle count since 88625ba: its settings' key
    # names that, so that its cases computed before are recomputed; seed 0's key is as it was
    for seeded in (dataclasses.replace(TINY, grid={"seed": (0, 1)}),
                   dataclasses.replace(TINY, parameters={**TINY.parameters, "seed": 2})):
        assert seeded.excitation_key()["particle_count"] == "seed 0's column"
    assert "particle_count" not in dataclasses.replace(TINY, grid={"seed": (0,)}).excitation_key()


def test_alike_cells_lower_the_cells_of_the_vertical_input_only():
    """The paper preset simulates 7 cells where the input moves every cell alike and
    vertically (Z of the isotropic design), one for all where its bed is jammed too (93 %
    fill: 0.35 mm above 2 mm balls; 75 %: 2.8 mm), its 14 elsewhere, and nothing is lowered
    where there are no particles; a count is only ever lowered, every cell (0) too."""
    s = PAPER.validated()
    for axis, cells in (("x", 14), ("y", 14), ("z", 7), ("rx", 14), ("ry", 14), ("rz", 14)):
        assert Case(axis, 0.5).parameters(s)["representative_cells"] == cells, axis
    assert [jammed(Case("z", f).parameters(s)) for f in (0.0, 0.75, 0.93)] == [False, False, True]
    assert Case("z", 0.93).parameters(s)["representative_cells"] == 1
    assert Case("x", 0.93).parameters(s)["representative_cells"] == 14
    assert Case("z", 0.93).parameters(dataclasses.replace(s, alike_cells=0))["representative_cells"] == 14
    assert Case("z", 0.0).parameters(s)["representative_cells"] == 14
    assert Case("z", 0.5).parameters(dataclasses.replace(s, alike_cells=0))["representative_cells"] == 14
    for alike, own, cells in ((7, 28, 7), (7, 14, 7), (19, 14, 14), (7, 0, 7), (1, 0, 1)):
        c = apply_overrides(s, {"representative_cells": own, "alike_cells": alike}).validated()
        assert Case("z", 0.5).parameters(c)["representative_cells"] == cells, (alike, own)
    assert dataclasses.replace(s, alike_cells=1).digest() != s.digest(), "the Z cases changed"
    assert "alike_cells" not in QUICK.validated().excitation_key(), "a sweep without it keeps its digest"


# ---------------------------------------------------------------- through the FMU

@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu-cache")


@pytest.fixture(scope="module")
def tiny_reference(tmp_path_factory, cache):
    """The two tiny cases, uninterrupted, in this process."""
    out = tmp_path_factory.mktemp("tiny-a")
    results = run_sweep(TINY, out, cache_dir=cache, progress=False)
    assert {r["host"] for r in results.values()} == {os.getpid()}, "the reference runs in this process"
    return assemble(results, TINY)


@pytest.mark.fmu
@pytest.mark.parametrize("estimator", ["full-record", "tfestimate"])
def test_zero_fill_sweep_equals_python_control(tmp_path, cache, design, estimator):
    """FRFs of the sweep at zero fill against the same estimator applied to the python-control
    reference's response to the same input (zeta = 0.02 to keep the ring-down short), within
    1 % of |H| plus (omega h)^2 wherever the reference's coherence exceeds 0.99 (everywhere
    for the full record)."""
    from mgsp_core.structure.linear import displacement_system
    from mgsp_core.structure.modal import reduced_model

    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z", "rx"), sweep_duration_s=3.0, tail_s=1.0,
                      ramp_s=0.05, amplitude_m=1e-4, amplitude_rad=1e-3, output_interval_s=4e-5,
                      parameters={"structural_damping_ratio": 0.02}, estimator=estimator,
                      jobs=1).validated()
    ds = assemble(run_sweep(s, tmp_path, cache_dir=cache, progress=False), s)
    rm = reduced_model(dataclasses.replace(
        design, structure=dataclasses.replace(design.structure, damping_ratio=0.02)))
    sys = displacement_system(rm)
    for axis in s.inputs:
        ex = linear_sweep(s.f_start, s.f_end, s.sweep_duration_s, s.output_interval_s, s.amplitude(axis),
                          t_ramp=s.ramp_s, t_tail=s.tail_s)
        u = np.zeros((6, ex.time.size))
        u[AXES.index(axis)] = ex.displacement
        y = control.forced_response(sys, ex.time, u).outputs
        outs = ("x", "y", "z") if axis in ("x", "z") else ("rx", "ry", "rz")
        for o in outs:
            ref = estimate_frf(ex.displacement, y[AXES.index(o)], s.output_interval_s,
                               s.frf_settings(ex.time.size))
            band = (ref.frequency >= s.f_start) & (ref.frequency <= s.f_end)
            h_ref, coh = ref.H[band], ref.coherence[band]
            np.testing.assert_array_equal(ref.frequency[band], ds["frequency"].values)
            h = ds["H"].sel(fill=0.0, input=axis, output=o).values
            good = coh > 0.99
            if o == axis:
                assert good.sum() > 50, f"{o}/{axis}: too few coherent bins"
            if good.any():
                # 1 % of |H|, plus the FMU's second-order time discretisation, (omega h)^2 of the
                # base amplitude, which dominates where |H| < 0.01 (above ~200 Hz at h = 2e-5 s;
                # measured 0.42 (omega h)^2 at 300 Hz)
                wh = 2 * np.pi * ds["frequency"].values[good] * s.output_interval_s
                err = np.abs(h[good] - h_ref[good]) / (0.01 * np.abs(h_ref[good]) + wh ** 2)
                assert err.max() < 1.0, (f"{o}/{axis}: FRF error {err.max():.3f} of the bound at "
                                         f"{ds['frequency'].values[good][err.argmax()]:.1f} Hz")


@pytest.mark.fmu
def test_interrupted_and_resumed_sweep_equals_uninterrupted(tmp_path, cache, tiny_reference):
    class Interrupt(Exception):
        pass

    def stop_after_first(case, result):
        raise Interrupt

    with pytest.raises(Interrupt):
        run_sweep(TINY, tmp_path, cache_dir=cache, progress=False, on_case_done=stop_after_first)
    assert len(list((tmp_path / "cases").glob("*.npz"))) == 1, "the finished case is on disk"
    assert not list((tmp_path / "cases").glob("*.tmp")), "no partial files"
    computed = []
    resumed = run_sweep(TINY, tmp_path, cache_dir=cache, progress=False,
                        on_case_done=lambda c, r: computed.append(c))
    assert len(computed) == 1, "the resumed sweep recomputes only the missing case"
    ds = assemble(resumed, TINY)
    _assert_same(ds, tiny_reference)
    again = []
    run_sweep(TINY, tmp_path, cache_dir=cache, progress=False, on_case_done=lambda c, r: again.append(c))
    assert again == [], "a finished sweep computes nothing"


def _stat(pid) -> list:
    """The fields of a process's /proc stat after its name (state first, then the parent's
    pid), or [] once it is gone (Linux)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return []
    return text[text.rindex(")") + 2:].split()


def _spawned_workers(pid: int) -> list:
    """Pids of the live multiprocessing workers spawned by process `pid` (Linux /proc)."""
    found = []
    for entry in Path("/proc").glob("[0-9]*"):
        fields = _stat(entry.name)
        try:
            spawned = b"spawn_main" in (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if fields[:1] != ["Z"] and fields[1:2] == [str(pid)] and spawned:
            found.append(int(entry.name))
    return found


@pytest.mark.fmu
@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="reads the process table from /proc")
@pytest.mark.parametrize("sig,status", [(signal.SIGTERM, 143), (signal.SIGKILL, -signal.SIGKILL)],
                         ids=["SIGTERM", "SIGKILL"])
def test_stopped_sweep_leaves_no_worker_running(tmp_path, cache, sig, status):
    """A sweep on two local workers stopped by SIGTERM terminates them and exits with 143; one
    killed outright leaves workers that end themselves. Either way its cores come back at once,
    though each case would run for minutes."""
    from harness.master import ensure_fmu

    ensure_fmu(cache)
    cmd = [sys.executable, "-m", "harness.cli", "sweep", "--fills", "0.25", "--inputs", "z,x",
           "--duration", "120", "--output-interval", "1e-3", "--set", "representative_cells=1",
           "--jobs", "2", "--no-progress", "--out", str(tmp_path / "out"), "--cache", str(cache)]
    sweep = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        deadline = time.monotonic() + 120
        while len(workers := _spawned_workers(sweep.pid)) < 2:
            assert sweep.poll() is None, sweep.stderr.read()
            assert time.monotonic() < deadline, "the sweep did not start its two workers"
            time.sleep(0.2)
        time.sleep(5.0)  # the workers set up their FMUs and start their cases
        workers = _spawned_workers(sweep.pid)  # the workers now run their cases
        sweep.send_signal(sig)
        deadline = time.monotonic() + 20
        while left := [w for w in workers if _stat(w)[:1] not in ([], ["Z"])]:
            assert time.monotonic() < deadline, f"worker processes {left} still run"
            time.sleep(0.2)
        assert sweep.wait(timeout=10) == status
        assert not list((tmp_path / "out").glob("cases/*")), "no case finished, none half-written"
    finally:
        for w in workers:
            try:
                os.kill(w, signal.SIGKILL)
            except ProcessLookupError:
                pass
        sweep.kill()
        sweep.wait()


@pytest.mark.fmu
def test_local_processes_and_local_cluster_equal_in_process_run(tmp_path, cache, tiny_reference):
    """The cases run in local worker processes and on a dask LocalCluster's workers (not in
    this process), and their results equal the in-process run's bit for bit."""
    from dask.distributed import Client, LocalCluster

    two = dataclasses.replace(TINY, jobs=2)
    pool = run_sweep(two, tmp_path / "pool", cache_dir=cache, progress=False)
    assert os.getpid() not in {r["host"] for r in pool.values()}, "jobs = 2 runs in worker processes"
    _assert_same(assemble(pool, two), tiny_reference)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            workers = set(client.run(os.getpid).values())
        res = run_sweep(TINY, tmp_path / "dask", scheduler=cluster.scheduler_address, cache_dir=cache,
                        progress=False)
    assert {r["host"] for r in res.values()} <= workers, "the cases run on the cluster's workers"
    assert os.getpid() not in workers
    _assert_same(assemble(res, TINY), tiny_reference)


def _assert_same(a, b):
    np.testing.assert_array_equal(a["frequency"].values, b["frequency"].values)
    # bitwise: the reduced model is computed on one BLAS thread in every process
    np.testing.assert_array_equal(a["H"].values, b["H"].values, err_msg="transmissibility differs")
    direct = [(i, i) for i in b["input"].values]
    for i, o in direct:
        np.testing.assert_array_equal(a["coherence"].sel(input=i, output=o).values,
                                      b["coherence"].sel(input=i, output=o).values,
                                      err_msg=f"coherence {o}/{i} differs")
    import json

    sa, sb = json.loads(a.attrs["settings"]), json.loads(b.attrs["settings"])
    sa.pop("jobs"), sb.pop("jobs")
    assert sa == sb


@pytest.mark.fmu
def test_stepped_zero_fill_equals_linear_steady_state(tmp_path, cache, design):
    """A stepped sine through the FMU at zero fill: the fundamentals' ratio is the linear
    model's steady-state transmissibility (amplitude within 0.5 %, phase within 0.5 deg)
    below, at and above the suspension modes (zeta = 0.05). The least settle (0.1 s) is
    the decay time 1/(zeta w) at 30 Hz: the dwell rule (tolerance 0.2 %) decides how long
    each step takes. (A sweep answers zero fill exactly instead: the simulated path is driven
    here directly, to test the stepped sine through the FMU.)"""
    from harness.master import FmuMaster, ensure_fmu
    from harness.sweep import Case, _run_stepped
    from mgsp_core.structure.linear import transmissibility
    from mgsp_core.structure.modal import reduced_model

    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z", "rz"), excitation="stepped",
                      frequencies_hz=(10.0, 30.4, 90.0), settle_s=0.1, measure_s=0.1,
                      settle_tolerance=0.002, output_interval_s=2e-5, amplitude_m=1e-4,
                      amplitude_rad=1e-3, parameters={"structural_damping_ratio": 0.05},
                      jobs=1).validated()
    rm = reduced_model(dataclasses.replace(
        design, structure=dataclasses.replace(design.structure, damping_ratio=0.05)))
    ref = transmissibility(rm, np.asarray(s.frequencies_hz))
    with FmuMaster(ensure_fmu(cache)) as master:
        for axis in s.inputs:
            m = _run_stepped(Case(axis, 0.0), s, master)
            np.testing.assert_array_equal(m.frequency, s.frequencies_hz)
            assert m.per_step["step_settled"].all(), "every step settles at zeta = 0.05"
            assert not m.exact
            h = m.H[AXES.index(axis)]
            r = ref[AXES.index(axis), AXES.index(axis)]
            np.testing.assert_allclose(np.abs(h / r), 1.0, atol=5e-3, err_msg=f"|{axis}/{axis}|")
            np.testing.assert_allclose(np.degrees(np.angle(h / r)), 0.0, atol=0.5,
                                       err_msg=f"phase {axis}/{axis} [deg]")


def test_stepped_sweep_zero_fill_is_the_linear_frf(tmp_path, capsys):
    """The main job's zero-fill column is computed, not simulated: it equals `mgsp linear-frf`
    at the step frequencies (to the CSV's 9 digits), is marked exact, and needs no FMU."""
    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z", "rx"), excitation="stepped",
                      frequencies_hz=(5.0, 30.0, 30.5, 300.0), jobs=1).validated()
    ds = assemble(run_sweep(s, tmp_path / "sweep", cache_dir=tmp_path / "no-fmu", progress=False), s)
    assert bool(ds["exact"].all()) and not (tmp_path / "no-fmu").exists()
    assert float(ds["simulated_s"].max()) == 0.0
    for axis in s.inputs:
        assert main(["linear-frf", "--input", axis, "--fmin", "5", "--fmax", "300", "--points", "2",
                     "--out", str(tmp_path)]) == 0
        h = ds["H"].sel(fill=0.0, input=axis).values
        with open(tmp_path / f"linear_frf_{axis}.csv") as fh:
            rows = list(csv.DictReader(fh))
        for row in rows:  # the CLI's two points are 5 and 300 Hz, the first and last steps
            k = list(s.frequencies_hz).index(round(float(row["freq_hz"]), 6))
            for o in AXES:
                assert float(row[f"{o}_mag"]) == pytest.approx(abs(h[AXES.index(o), k]), rel=1e-8)
    assert "The 0 % column is exact" in summary_table(ds)


def test_a_case_is_keyed_by_its_design_file_contents(tmp_path):
    """A case built from a design file (``config_file``) is stored under a digest of the
    file's contents: a rerun after the file changed (a heavier payload) recomputes the case
    from the new design, within the same process too, and a rerun with the file as it was
    resumes the first result unchanged."""
    from mgsp_core.config import default_design, save_design

    design, path = default_design(), tmp_path / "design.toml"
    save_design(design, path)
    first = path.read_bytes()
    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z",), excitation="stepped",
                      frequencies_hz=(20.0, 40.0), parameters={"config_file": str(path)}, jobs=1).validated()

    def sweep():
        done = []
        res = run_sweep(s, tmp_path / "sweep", cache_dir=tmp_path / "no-fmu", progress=False,
                        on_case_done=lambda c, r: done.append(c))
        (r,) = res.values()
        return np.abs(r["H"][AXES.index("z")]), len(done)

    h_light, n = sweep()
    assert n == 1
    save_design(dataclasses.replace(design, payload=dataclasses.replace(design.payload, mass_kg=20.0)), path)
    h_heavy, n = sweep()
    assert n == 1, "the edited design file's case is computed, not resumed"
    assert h_heavy[1] < 0.8 * h_light[1], "the heavier payload transmits less above resonance"
    assert len(list((tmp_path / "sweep" / "cases").glob("*.npz"))) == 2, "the first result is kept"
    path.write_bytes(first)
    h_again, n = sweep()
    assert n == 0 and np.array_equal(h_again, h_light), "the file as it was resumes its case"


def test_an_unreadable_design_file_is_refused_naming_it(tmp_path):
    from harness.case_design import design_file_digest

    missing = tmp_path / "missing.toml"
    with pytest.raises(InputError, match=r"config_file = '.*missing.toml': cannot be read"):
        design_file_digest({"config_file": str(missing)})
    assert design_file_digest({}) == design_file_digest({"config_file": ""}) == ""


@pytest.mark.fmu
def test_stepping_master_equals_fmpy_simulate(cache):
    """FmuMaster.stepper (the stepped sine's own master loop) drives the FMU as
    fmpy.simulate_fmu does: with a fixed dwell its record equals simulate_fmu's run of the
    same signal to round-off (simulate_fmu interpolates its input table at each
    communication point, which moves the samples by an ulp; the stepper sets them)."""
    from harness.master import FmuMaster, base_motion_input, ensure_fmu
    from harness.stepped import DwellRule, measure_stepped, stepped_sine

    h, freqs, amp = 2e-5, np.array([20.0, 45.0]), 1e-4
    outputs = ["payload_z", "payload_x", "base_fz"]
    params = {"fill_fraction": 0.0, "structural_damping_ratio": 0.02}
    with FmuMaster(ensure_fmu(cache)) as m:
        advance, y0 = m.stepper(["base_z", "base_vz", "base_az"], outputs, params)
        rule = DwellRule(np.array([4, 6]), np.array([3, 5]), 0.03, 2)
        rec = measure_stepped(advance, y0, freqs, h, amp, rule, [0])
        open_loop = stepped_sine(freqs, h, amp, rule)
        for name in ("time", "displacement", "velocity", "acceleration"):
            np.testing.assert_array_equal(getattr(rec.excitation, name),
                                          getattr(open_loop.excitation, name), err_msg=name)
        np.testing.assert_array_equal(rec.measure_slices, open_loop.measure_slices)
        ref = m.run(base_motion_input("z", open_loop.excitation), outputs, h, params,
                    stop_time=float(open_loop.excitation.time[-1]))
    n = rec.excitation.time.size
    for k, name in enumerate(outputs):
        # round-off of the run's own scale: the base amplitude for motions, the force's peak
        scale = amp if name.startswith("payload") else np.abs(ref.outputs[name]).max()
        np.testing.assert_allclose(rec.outputs[k], ref.outputs[name][:n], rtol=0, atol=1e-10 * scale,
                                   err_msg=name)


@pytest.mark.fmu
def test_cli_stepped_sweep_of_one_frequency_ends_with_summary_and_figures(tmp_path, cache, capsys):
    """One step frequency: the case, NetCDF, CSV, the printed summary and the figures; no UFF58
    (pyuff cannot write a one-point abscissa), and summary.md says so."""
    argv = ["sweep", "--preset", "paper", "--fills", "0", "--inputs", "rz", "--frequencies", "28",
            "--tolerance", "0", "--cache", str(cache), "--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "| θZ/θZ (14) | " in out and " @ 28 Hz |" in out, out
    assert len(list((tmp_path / "cases").glob("*.npz"))) == 1
    assert (tmp_path / "transmissibility.nc").is_file() and (tmp_path / "transmissibility.csv").is_file()
    assert UFF58_ONE_POINT_NOTE in (tmp_path / "summary.md").read_text()
    assert not (tmp_path / "uff58").exists()
    assert sorted(p.name for p in (tmp_path / "figures").glob("*.png")) == [
        "fig12_rx_over_rz.png", "fig13_ry_over_rz.png", "fig14_rz_over_rz.png"]


def test_exact_column_locates_the_linear_peak(tmp_path):
    """With refined peaks the exact zero-fill column adds steps on the linear model until its
    peak (zeta = 1/600, about 0.05 Hz wide at half power) lies within EXACT_RESOLUTION_HZ of a
    step: the largest step is within it of the linear model's own peak (found on a dense grid)
    and its |H| within 0.1 % of that peak's."""
    from harness.presets import EXACT_RESOLUTION_HZ
    from mgsp_core.config import default_design
    from mgsp_core.structure.linear import transmissibility
    from mgsp_core.structure.modal import reduced_model

    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z",), excitation="stepped",
                      frequencies_hz=(5.0, 20.0, 26.0, 29.0, 32.0, 36.0, 100.0), peak_resolution_hz=0.1,
                      jobs=1).validated()
    ds = assemble(run_sweep(s, tmp_path / "sweep", cache_dir=tmp_path / "no-fmu", progress=False), s)
    z = np.abs(ds["H"].sel(fill=0.0, input="z", output="z"))
    f_step = float(z.idxmax("frequency"))
    rm = reduced_model(default_design())
    dense = np.arange(f_step - 0.05, f_step + 0.05, 1e-5)
    h = np.abs(transmissibility(rm, dense)[2, 2])
    assert abs(f_step - dense[np.argmax(h)]) <= EXACT_RESOLUTION_HZ
    assert float(z.max()) == pytest.approx(h.max(), rel=1e-3)
    assert ds.sizes["frequency"] > len(s.frequencies_hz)


def test_levels_are_a_dimension(tmp_path):
    """Excitation levels: a `level` dimension in the Dataset, a column of the CSV, files of
    the UFF58 and sections of the summary; the level figures are written. Exact (zero-fill)
    cases answer every level alike (the linear model does not depend on it)."""
    from harness.figures import paper_figures
    from harness.results import level_characteristics, write_all

    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z", "rx"), excitation="stepped",
                      frequencies_hz=(5.0, 25.0, 29.0, 31.0, 36.0, 100.0), peak_resolution_hz=0.1,
                      levels=(0.1, 1.0), level_kind="acceleration", jobs=1).validated()
    assert [c.name() for c in cases(s)][:2] == ["z_fill0.0000_level0.1", "rx_fill0.0000_level0.1"]
    ds = assemble(run_sweep(s, tmp_path / "sweep", cache_dir=tmp_path / "no-fmu", progress=False), s)
    assert ds["H"].dims == ("level", "fill", "input", "output", "frequency")
    np.testing.assert_array_equal(ds["H"].sel(level=0.1).values, ds["H"].sel(level=1.0).values)
    ch = level_characteristics(ds)
    z = ch.sel(input="z", fill=0.0, level=1.0)
    assert float(z["peak"]) > 250 and float(z["zeta_peak"]) == pytest.approx(0.5 / float(z["peak"]))
    assert np.isnan(float(z["zeta_half_power"])), "the steps do not bracket a 0.05 Hz band"
    paths = write_all(ds, tmp_path / "out")
    text = paths["table"].read_text()
    assert "## Level 0.1 (base acceleration amplitude [g" in text and "## The damper over level" in text
    with open(paths["csv"]) as fh:
        assert next(csv.reader(fh))[0] == "level"
    assert len(paths["uff58"]) == 2
    figs = {p.name for p in paper_figures(ds, tmp_path / "figures")}
    assert {"level_z.png", "level_rx.png", "family_z_fill00.png"} <= figs


def test_level_amplitudes():
    """A level is the base displacement [m, rad], or the base acceleration in g (a rotation's
    at the top platform's rim); bad levels are refused naming the field."""
    s = SweepSettings(levels=(0.5,), level_kind="acceleration").validated()
    assert s.base_amplitude("x", 0.5, 0.2) == (pytest.approx(0.5 * 9.80665), "acceleration")
    assert s.base_amplitude("rz", 0.5, 0.2) == (pytest.approx(0.5 * 9.80665 / 0.2), "acceleration")
    d = SweepSettings(levels=(1e-5, 1e-4)).validated()
    assert d.base_amplitude("rx", 1e-4, 0.2) == (1e-4, "displacement")
    assert d.base_amplitude("rx", None, 0.2) == (d.amplitude_rad, "displacement")
    for bad, field in (({"levels": (0.0,)}, "level"), ({"levels": (1.0, 1.0)}, "levels"),
                       ({"level_kind": "velocity"}, "level_kind")):
        with pytest.raises(InputError, match=field):
            SweepSettings(**bad).validated()


def test_half_power_damping_of_a_single_mode():
    """The half-power band of a base-excited single mode (zeta = 0.02) sampled every 0.05 Hz
    gives zeta within 2 %; sampled every 2 Hz the band (1.2 Hz) is not bracketed: nan."""
    from harness.results import half_power_damping

    for df, expect in ((0.05, 0.02), (2.0, None)):
        f = np.arange(5.0, 60.0, df)
        r = f / 30.0
        m = np.abs((1 + 0.04j * r) / (1 - r**2 + 0.04j * r))
        z = half_power_damping(f, m)
        if expect is None:
            assert np.isnan(z)
        else:
            assert z == pytest.approx(expect, rel=0.02)


@pytest.mark.fmu
def test_acceleration_level_drives_the_fmu(cache):
    """A case at an acceleration level of 0.2 g (Z, zero fill, simulated through the FMU):
    the payload's steady amplitude is |H| times the base displacement 0.2 g / (2 pi f)^2, and
    the FMU's bellows strokes are the linear model's at that base motion."""
    from harness.master import FmuMaster, ensure_fmu
    from harness.sweep import Case, _run_stepped

    f = 40.0
    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z",), excitation="stepped", frequencies_hz=(f,),
                      settle_s=0.2, measure_s=0.1, settle_tolerance=0.002, output_interval_s=2e-5,
                      levels=(0.2,), level_kind="acceleration",
                      parameters={"structural_damping_ratio": 0.05}, jobs=1).validated()
    with FmuMaster(ensure_fmu(cache)) as master:
        m = _run_stepped(Case("z", 0.0, level=0.2), s, master)
    cycle = int(round(1 / f / m.communication_step_s))

    def steady(name):  # amplitude over the last cycle
        last = m.outputs[name][-cycle:]
        return 0.5 * (last.max() - last.min())

    base = 0.2 * 9.80665 / (2 * np.pi * f) ** 2
    assert steady("payload_z") == pytest.approx(abs(m.H[2, 0]) * base, rel=1e-2)
    # the FMU's leg outputs: the bellows strokes of the linear model at this base motion
    from harness.case_design import fmu_design
    from mgsp_core.structure.modal import leg_transmissibility, reduced_model

    stroke, _ = leg_transmissibility(reduced_model(fmu_design(Case("z", 0.0).parameters(s))), [f])
    for leg in range(6):
        assert steady(f"leg_stroke_{leg + 1}") == pytest.approx(abs(stroke[leg, 2, 0]) * base, rel=1e-2)


def test_envelope_marks_levels_beyond_the_limits(tmp_path):
    """Exact Z cases at 1e-6 and 1e-3 m: the envelope grows in proportion to the level; at
    1e-3 m the resonant bellows stroke (about 300 x the base's) passes the 5 mm limit, the case
    is marked beyond the envelope in the Dataset, the summary (§) and the figures; at 1e-6 m it
    is within. The flexure strain is the rotation x d / (2 L) of the design's hinge."""
    from harness.figures import figure_data
    from harness.results import levels_beyond, write_all
    from mgsp_core.config import default_design

    s = SweepSettings(preset="test", fills=(0.0,), inputs=("z",), excitation="stepped",
                      frequencies_hz=(5.0, 25.0, 29.0, 31.0, 36.0), peak_resolution_hz=0.1,
                      levels=(1e-6, 1e-3), jobs=1).validated()
    ds = assemble(run_sweep(s, tmp_path / "sweep", cache_dir=tmp_path / "no-fmu", progress=False), s)
    lo, hi = (ds.sel(level=v, fill=0.0, input="z") for v in (1e-6, 1e-3))
    for k in ("max_stroke_m", "max_flexure_rotation_rad", "max_payload_rotation_rad"):
        assert float(hi[k]) == pytest.approx(1e3 * float(lo[k]), rel=1e-9)
    hinge = default_design().leg.hinge
    assert float(hi["max_flexure_strain"]) == pytest.approx(
        float(hi["max_flexure_rotation_rad"]) * hinge.diameter_m / (2 * hinge.length_m))
    assert float(hi["max_stroke_m"]) > 0.005 and bool(lo["within_envelope"]) and not bool(hi["within_envelope"])
    text = write_all(ds, tmp_path / "out")["table"].read_text()
    high = text.split("## Level 0.001")[1].split("## The damper")[0]
    assert "§" in high and "beyond the operating envelope" in high
    assert "§" not in text.split("## Level 1e-06")[1].split("## Level 0.001")[0]
    damper = next(r for r in text.split("## The damper over level")[1].splitlines() if r.startswith("| Z/Z"))
    low_cell, high_cell = damper.split(" | ")[2:4]
    assert "§" not in low_cell and "§" in high_cell
    assert figure_data(ds, "z", "z", {"level": 1e-3}).beyond == {0.0}
    np.testing.assert_array_equal(levels_beyond(ds, "z", 0.0), [False, True])  # dashed, crossed


@pytest.mark.parametrize("preset", [QUICK, PAPER], ids=["quick", "paper"])
def test_presets_rotational_level_keeps_the_undamped_resonance_elastic(preset, tmp_path):
    """At the presets' rotational level the exact zero-fill thetaX and thetaZ cases, their
    undamped peaks (|H| about 300) located to 1e-3 Hz, stay inside the envelope: the worst
    flexure elastic and the bellows within their stroke; so does every case with particles,
    whose damping only lowers the peak. Ten times the level (the presets' earlier 1e-3 rad)
    bends a flexure past yield."""
    from mgsp_core.config import default_design

    leg = default_design().leg
    for factor, inside in ((1.0, True), (10.0, False)):
        s = dataclasses.replace(PAPER, fills=(0.0,), inputs=("rx", "rz"), peak_resolution_hz=0.1,
                                amplitude_rad=factor * preset.amplitude_rad, jobs=1).validated()
        res = run_sweep(s, tmp_path / f"x{factor:g}", cache_dir=tmp_path / "no-fmu", progress=False)
        for case, r in res.items():
            assert np.abs(r["H"][AXES.index(case.input)]).max() > 250, "the undamped peak is located"
            assert bool(r["within_envelope"]) is inside, (case, factor, r["max_flexure_strain"], r["max_stroke_m"])
        worst = max(r["max_flexure_strain"] for r in res.values())
        assert (worst < leg.hinge.yield_strain) is inside


@pytest.mark.parametrize("preset", [QUICK, PAPER], ids=["quick", "paper"])
def test_presets_levels_pass_the_contact_guard_at_the_undamped_resonance(preset):
    """The simulator refuses a step whose wall speed its DEM step cannot resolve. At each
    preset's levels, even the undamped zero-fill resonance (|H| about 300, the largest steady
    response a case can have; particles only damp it) moves the cell walls slower than the
    guard admits at the preset's particles, with a factor of at least 1.5 to spare: the guard
    as the simulator evaluates it (rigid and modal parts of the top platform's velocity, the
    farthest cell of the platform), over 29-32 Hz every 1e-4 Hz. (At the earlier 10 steps per
    contact the quick preset's X input failed this, and mgsp sweep with it.)"""
    from harness.case_design import fmu_design
    from harness.sweep import Case
    from mgsp_core.coupled.kernels import wall_speed
    from mgsp_core.coupled.simulator import resolved_speed
    from mgsp_core.particles.bed import choose_time_step
    from mgsp_core.particles.honeycomb import honeycomb_layout
    from mgsp_core.structure.modal import modal_transmissibility, reduced_model

    assert not preset.levels, "the presets use one level per axis"
    design = fmu_design(Case("z", max(preset.fills)).parameters(preset))
    rm = reduced_model(design)
    limit = resolved_speed(choose_time_step(design.particles))
    layout = honeycomb_layout(design.top_platform, design.geometry)
    cells = np.zeros((len(layout.centres_m), 3))
    cells[:, :2] = np.asarray(layout.centres_m)[:, :2]
    reach = float(np.max(np.linalg.norm(cells + rm.platform_centre_m - rm.ref_m, axis=1)))
    f = np.linspace(29.0, 32.0, 30001)
    w, h = 2.0 * np.pi * f, modal_transmissibility(rm, f)
    for axis in preset.inputs:
        j = AXES.index(axis)
        rigid = rm.rigid_top[:, j][:, None]  # the guard adds the rigid and the modal parts' magnitudes
        per_m = np.abs(rigid) + np.abs(h[:, j] - rigid)
        v_top = per_m * w * preset.amplitude(axis)
        assert per_m[j].max() > 250, "the undamped peak is resolved"
        speed = max(wall_speed(v_top[:, k], reach) for k in range(f.size))
        assert 1.5 * speed < limit, (axis, speed, limit)


def test_tolerance_draws_give_the_cross_axis_peaks(tmp_path, capsys):
    """`--draws 3` with a 1 % leg-stiffness tolerance: three builds as a grid dimension, each
    exact case on its own deviated design; their X/Z peaks (none in the symmetric design) and
    the table of their distribution in the summary. Without a tolerance, --draws is refused."""
    out = tmp_path / "mc"
    args = ["sweep", "--preset", "paper", "--fills", "0", "--inputs", "z", "--frequencies", "5,25,29,31,36,100",
            "--peak-resolution", "0.1", "--draws", "3", "--set", "leg_stiffness_tolerance=0.01",
            "--out", str(out), "--no-progress"]
    assert main(args) == 0
    from harness.results import peak_amplification, read_netcdf

    ds = read_netcdf(out / "transmissibility.nc")
    assert list(ds["tolerance_seed"].values) == [1, 2, 3]
    peak, _ = peak_amplification(ds)
    xz = peak.sel(fill=0.0, input="z", output="x").values
    assert np.all(xz > 1.0) and len(set(xz.round(6))) == 3, "each build couples Z into X its own way"
    text = (out / "summary.md").read_text()
    assert "## Cross-axis peaks over the tolerance draws" in text and "| X/Z (5) | 0 % |" in text
    capsys.readouterr()
    bare = [a for a in args if a not in ("--set", "leg_stiffness_tolerance=0.01")]
    assert main(bare[:-3] + ["--out", str(tmp_path / "none"), "--no-progress"]) == 2
    assert "--draws = 3: needs a tolerance > 0" in capsys.readouterr().err


@pytest.mark.fmu
def test_a_downward_case_starts_from_rest_at_its_highest_step(tmp_path, cache):
    """direction = down: the highest step is run first, from rest, so it holds bit for bit what
    that step gives alone; the results hold the steps in ascending frequency; the case is not
    the upward one (another digest, another path to the lower steps)."""
    base = SweepSettings(preset="test", fills=(0.25,), inputs=("z",), excitation="stepped",
                         frequencies_hz=(40.0, 50.0, 60.0), settle_s=0.02, measure_s=0.02, settle_tolerance=0.0,
                         transition_s=0.01, output_interval_s=1e-4, amplitude_m=3e-4,
                         parameters={"representative_cells": 7, "particle_youngs_modulus": 6e7}, jobs=1).validated()
    down = dataclasses.replace(base, direction="down").validated()
    assert down.digest() != base.digest() and down.run_order() == (60.0, 50.0, 40.0)
    (case, r), = run_sweep(down, tmp_path / "down", cache_dir=cache, progress=False).items()
    (_, top), = run_sweep(dataclasses.replace(base, frequencies_hz=(60.0,)).validated(), tmp_path / "top",
                          cache_dir=cache, progress=False).items()
    (_, up), = run_sweep(base, tmp_path / "up", cache_dir=cache, progress=False).items()
    np.testing.assert_array_equal(r["frequency"], [40.0, 50.0, 60.0])
    np.testing.assert_array_equal(r["H"][:, -1:], top["H"])
    assert not np.array_equal(r["H"][:, 0], up["H"][:, 0]), "40 Hz is reached from above, not from rest"


@pytest.mark.fmu
def test_a_z_case_simulates_its_alike_cells(tmp_path, cache):
    """With alike_cells 1 a Z case of 8 cells runs, bit for bit, as the same case set to one
    cell, and records the count; a thetaZ case keeps its own cells."""
    base = SweepSettings(preset="test", fills=(0.25,), inputs=("z", "rz"), excitation="stepped",
                         frequencies_hz=(60.0,), settle_s=0.02, measure_s=0.02, settle_tolerance=0.0,
                         transition_s=0.01, output_interval_s=1e-4, amplitude_m=3e-4, amplitude_rad=3e-3,
                         parameters={"representative_cells": 8, "particle_youngs_modulus": 6e7}, jobs=1)
    alike = run_sweep(dataclasses.replace(base, alike_cells=1).validated(), tmp_path / "alike",
                      cache_dir=cache, progress=False)
    one = run_sweep(apply_overrides(base, {"representative_cells": 1, "inputs": ("z",)}).validated(),
                    tmp_path / "one", cache_dir=cache, progress=False)
    own = run_sweep(dataclasses.replace(base, inputs=("rz",)).validated(), tmp_path / "own",
                    cache_dir=cache, progress=False)
    z, rz = Case("z", 0.25), Case("rz", 0.25)
    np.testing.assert_array_equal(alike[z]["H"], one[z]["H"])
    np.testing.assert_array_equal(alike[rz]["H"], own[rz]["H"])
    assert (alike[z]["representative_cells"], alike[rz]["representative_cells"]) == (1, 8)
    ds = assemble(alike, dataclasses.replace(base, alike_cells=1).validated())
    assert ds["representative_cells"].sel(input="z", fill=0.25) == 1


@pytest.mark.fmu
def test_step_runs_are_the_chunks_run_alone(tmp_path, cache):
    """A particle case's steps in two independent runs on two workers: the merged case holds,
    bit for bit, what each chunk of steps gives as a sweep of its own (each from rest), in
    ascending frequency, with the runs' simulated times summed; the runs' own files are gone
    once the case is whole, and a rerun computes nothing."""
    from harness.presets import step_chunks

    base = SweepSettings(preset="test", fills=(0.25,), inputs=("z",), excitation="stepped",
                         frequencies_hz=(60.0, 40.0, 50.0), settle_s=0.02, measure_s=0.02, settle_tolerance=0.0,
                         transition_s=0.01, output_interval_s=1e-4, amplitude_m=3e-4,
                         parameters={"representative_cells": 7, "particle_youngs_modulus": 6e7}, jobs=1)
    split = dataclasses.replace(base, step_runs=2, jobs=2).validated()
    assert step_chunks(split.frequencies_hz, 2) == [(40.0, 50.0), (60.0,)]
    whole = run_sweep(split, tmp_path / "split", cache_dir=cache, progress=False)
    (case, r), = whole.items()
    assert not list((tmp_path / "split" / "cases").glob("*_run*")), "the runs' files are merged away"
    alone = [run_sweep(dataclasses.replace(base, frequencies_hz=chunk).validated(), tmp_path / f"chunk{k}",
                       cache_dir=cache, progress=False)[case] for k, chunk in enumerate(step_chunks(split.frequencies_hz, 2))]
    np.testing.assert_array_equal(r["frequency"], [40.0, 50.0, 60.0])
    np.testing.assert_array_equal(r["H"], np.hstack([a["H"] for a in alone]))
    np.testing.assert_array_equal(r["step_dwell_s"], np.concatenate([a["step_dwell_s"] for a in alone]))
    assert r["simulated_s"] == pytest.approx(sum(a["simulated_s"] for a in alone), rel=1e-12)
    assert r["max_stroke_m"] == max(a["max_stroke_m"] for a in alone)
    assert r["dissipated_energy_j"] > 0
    again = []
    run_sweep(split, tmp_path / "split", cache_dir=cache, progress=False, on_case_done=lambda c, x: again.append(c))
    assert again == []
    # stopped after the last run was stored but before the join: the rerun joins, computes nothing
    from harness.sweep import case_path, save_case

    stopped = tmp_path / "stopped"
    for k, a in enumerate(alone):
        save_case(case_path(stopped, split, case, k), case, a)
    computed = []
    joined = run_sweep(split, stopped, cache_dir=tmp_path / "no-fmu", progress=False,
                       on_case_done=lambda c, x: computed.append(c))[case]
    assert computed == [] and not list((stopped / "cases").glob("*_run*"))
    np.testing.assert_array_equal(joined["H"], r["H"])


def test_paper_steps_off_the_suspension_band_lie_on_the_smooth_background(reduced):
    """Outside the suspension band (within the windows' line separation of its six modes, where
    the dwell rule resolves the resonance) every paper-preset step lies at least that separation,
    LINE_SEPARATION_CYCLES / measure_s = 5 Hz, from every mode of the structure (a glide's
    ringing is then a line its windows fit), and where a 1 % shift of frequency moves no direct
    |H| of the structure by more than 10 % (its value does not hang on the structure's exact
    frequencies). The steps of before the twenty-sixth session fail both: 100 Hz lay 0.6 Hz above
    the legs' modes at 99.1-99.4 Hz, 220 Hz on X's antiresonance."""
    modes = np.sort(reduced.omega_rad_s) / (2 * np.pi)
    gap = LINE_SEPARATION_CYCLES / PAPER.measure_s

    def off_band(steps):
        return [f for f in steps if np.min(np.abs(modes[:6] - f)) >= gap]

    def nearest_mode(f):
        return float(np.min(np.abs(modes - f)))

    def sensitivity(f):
        h = np.abs(np.diagonal(modal_transmissibility(reduced, np.array([0.99 * f, f, 1.01 * f]))).T)
        return float(np.max(np.maximum(h[:, [0, 2]] / h[:, [1]], h[:, [1]] / h[:, [0, 2]])))

    steps = off_band(PAPER.frequencies_hz)
    assert 5.0 in steps and 300.0 in steps and 30.0 not in steps
    assert min(nearest_mode(f) for f in steps) >= gap
    assert max(sensitivity(f) for f in steps) <= 1.1, {f: sensitivity(f) for f in steps}
    assert nearest_mode(100.0) < 1.0 and sensitivity(100.0) > 10.0 and sensitivity(220.0) > 10.0, \
        "the premise: 100 and 220 Hz lie on the structure's sharp features"


def test_locked_steps_are_the_steps_below_the_sleep_limits():
    """SweepSettings.locked at 93 % fill: the resonance is simulated, the quasi-static limit
    is locked exactly while the base's own acceleration (|H| -> 1 at 5 Hz) stays below half a
    g, by displacement or acceleration level; a sideways input (X, thetaZ) on the jammed bed
    while the cells also stay below the sliding limit, half the friction coefficient (0.3) of
    g, rocked too (thetaX off resonance, 5-23 and 36-300 Hz at 1e-4 rad). A bed one sphere
    deep (25 % fill) rolls: a sideways input's steps off resonance (X 5-23 and 75 Hz at 1e-4 m,
    not 25-36 Hz, nor 100 Hz, where the 99 Hz modes lift the bed; thetaX 5-28 and
    33-100 Hz, not 29 Hz) come from its rolling bed below the rolling limit (1.05 g times
    half); thetaX at 50 % fill 23-25.5, 36, 100 and 150 Hz, at 75 % 23 Hz but not 100 Hz,
    which lies below the sliding limit but where a loss in the bed would move |H| by more
    than OFF_RESONANCE_BOUND (1 %; taken at 2 %); a loose bed of several layers
    (50 % fill) takes the locked bed's steps below the sliding limit off resonance (X 5-15 Hz);
    no case without locked_steps, with a peak refinement, with sleeping off or without
    particles takes any."""
    from harness.presets import STANDARD_GRAVITY_M_S2 as G

    s = dataclasses.replace(PAPER, fills=(0.93,), inputs=("z",)).validated()
    z = Case("z", 0.93).parameters(s)
    np.testing.assert_array_equal(s.locked(z, "z", (5.0, 29.0, 300.0), 1e-4), [True, False, True])
    w2 = (2 * np.pi * 5.0) ** 2
    assert s.locked(z, "z", (5.0,), 0.45 * G / w2)[0] and not s.locked(z, "z", (5.0,), 0.55 * G / w2)[0]
    assert s.locked(z, "z", (5.0,), 0.45 * G, "acceleration")[0]
    assert not s.locked(z, "z", (5.0,), 0.55 * G, "acceleration")[0]
    x = Case("x", 0.93).parameters(s)
    # X at 1e-4 m: 0.13 g at the cells at 15 Hz, 0.35 g at 20 Hz
    np.testing.assert_array_equal(s.locked(x, "x", (5.0, 15.0, 20.0, 29.0), 1e-4), [True, True, False, False])
    assert s.locked(x, "x", (5.0,), 0.13 * G, "acceleration")[0]
    assert not s.locked(x, "x", (5.0,), 0.16 * G, "acceleration")[0]
    rz = Case("rz", 0.93).parameters(s)
    np.testing.assert_array_equal(s.locked(rz, "rz", (5.0, 28.0, 300.0), 1e-4), [True, False, True])
    rx = Case("rx", 0.93).parameters(s)
    np.testing.assert_array_equal(s.locked(rx, "rx", (5.0, 23.0, 25.0, 29.0, 33.0, 36.0, 300.0), 1e-4),
                                  [True, True, False, False, False, True, True])
    x25 = Case("x", 0.25).parameters(s)
    np.testing.assert_array_equal(s.locked(x25, "x", (5.0, 23.0, 25.0, 29.0, 33.0, 36.0, 75.0, 100.0), 1e-4),
                                  [True, True, False, False, False, False, True, False])
    assert s.locked(x25, "x", (5.0,), 0.45 * G, "acceleration")[0]
    assert not s.locked(x25, "x", (5.0,), 0.6 * G, "acceleration")[0]
    rx25 = Case("rx", 0.25).parameters(s)
    np.testing.assert_array_equal(s.locked(rx25, "rx", (5.0, 23.0, 25.0, 27.5, 29.0, 33.0, 36.0, 55.0, 100.0),
                                           1e-4), [True, True, True, True, False, True, True, True, True])
    rx50 = Case("rx", 0.5).parameters(s)
    np.testing.assert_array_equal(s.locked(rx50, "rx", (23.0, 25.0, 25.5, 36.0, 100.0, 150.0), 1e-4),
                                  [True, True, True, True, True, True])
    rx75 = Case("rx", 0.75).parameters(s)
    np.testing.assert_array_equal(s.locked(rx75, "rx", (23.0, 100.0), 1e-4), [True, False])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(presets, "OFF_RESONANCE_BOUND", 0.02)
        assert s.locked(rx75, "rx", (100.0,), 1e-4)[0]
    assert s.locked_model(x25, "x") is not s.locked_model(x, "x")
    x50 = Case("x", 0.5).parameters(s)
    np.testing.assert_array_equal(s.locked(x50, "x", (5.0, 15.0, 20.0, 29.0, 100.0), 1e-4),
                                  [True, True, False, False, False])
    assert not s.locked(x50, "x", (15.0,), 0.16 * G, "acceleration")[0]  # above the sliding limit
    assert s.locked_model(x50, "x") is locked_bed_model(x50)[0] and s.locked_model(Case("z", 0.0).parameters(s), "z") is None
    for settings, params, axis in ((dataclasses.replace(s, locked_steps=False), z, "z"),
                                   (dataclasses.replace(s, peak_resolution_hz=0.1), z, "z"),
                                   (s, {**z, "sleep_fraction": 0.0}, "z"),
                                   (s, Case("z", 0.0).parameters(s), "z")):
        assert not settings.locked(params, axis, (5.0, 10.0), 1e-4).any()
    with pytest.raises(InputError, match=r"locked_steps = 1: must be true or false"):
        dataclasses.replace(s, locked_steps=1).validated()


def test_driven_modes_follow_the_platform_symmetry():
    """SweepSettings.driven_modes (the start ramp's modes): on the axisymmetric platform Z
    drives the axial mode alone and thetaZ the twist alone, X the lateral and rocking pairs
    (and, where the axial mode lies within 0.03 Hz of them, mixed with it) but not the twist,
    where the bed's mass splits the six (25-93 % fill); without particles, where the isotropic
    design makes them almost equal and mixes them, some of the bare structure's six."""
    from mgsp_core.structure.modal import reduced_model

    p = Case("z", 0.0).parameters(PAPER)
    bare = PAPER.driven_modes(p, "z")
    assert 1 <= len(bare) <= 6 and np.isin(bare, reduced_model(fmu_design(p)).frequencies_hz[:6]).all()
    for fill in (0.25, 0.5, 0.93):
        for axis in ("z", "rz", "x"):  # each input's own still bed (a monolayer rolls sideways)
            p = Case(axis, fill).parameters(PAPER)
            rm = PAPER.locked_model(p, axis)
            modes = rm.frequencies_hz[:6]
            twist, axial = (modes[np.argmax(np.abs(rm.phi_top[k, :6]))] for k in (5, 2))
            driven = PAPER.driven_modes(p, axis)
            if axis == "z":
                np.testing.assert_array_equal(driven, [axial])
            elif axis == "rz":
                np.testing.assert_array_equal(driven, [twist])
            else:
                assert len(driven) >= 4 and twist not in driven, (fill, driven, modes)


def test_ringing_modes_drop_where_a_vertical_input_wakes_the_bed():
    """SweepSettings.ringing_modes (the start ramp's modes): a Z input's start rings the axial
    mode exactly where its still bed sleeps, the steps its locked bed would answer
    (SweepSettings.locked: the cells below the lift-off limit), at 25 and 93 % fill, 23 and
    29 Hz, from 1e-6 to 1e-4 m; the paper level wakes the bed at both (none ring), 1e-6 m
    does not. Sideways and rotation inputs, and zero fill, ring every driven mode."""
    woken = []
    for fill in (0.25, 0.93):
        p = Case("z", fill).parameters(PAPER)
        driven = PAPER.driven_modes(p, "z")
        for f in (23.0, 29.0):
            for a in (1e-6, 1e-5, 1e-4):
                ringing = PAPER.ringing_modes(p, "z", f, a)
                asleep = PAPER.locked(p, "z", [f], a)[0]
                np.testing.assert_array_equal(ringing, driven if asleep else driven[:0])
                woken.append((a, bool(asleep)))
    assert all(asleep == (a == 1e-6) for a, asleep in woken if a != 1e-5), woken
    for axis in ("x", "rx", "rz"):
        p = Case(axis, 0.93).parameters(PAPER)
        np.testing.assert_array_equal(PAPER.ringing_modes(p, axis, 29.0, 1e-4), PAPER.driven_modes(p, axis))
    p = Case("z", 0.0).parameters(PAPER)
    np.testing.assert_array_equal(PAPER.ringing_modes(p, "z", 29.0, 1e-4), PAPER.driven_modes(p, "z"))


@pytest.mark.fmu
def test_locked_steps_come_from_the_locked_bed_and_the_rest_is_simulated(tmp_path, cache):
    """A Z case at 25 % fill, 3e-4 m: 10 and 15 Hz keep the locked bed's cells below half a g
    and are its reduced model's modal sum exactly (python-control's model of it to 1e-12 of
    the response); 40 Hz is simulated, bit for bit the case of that step alone (from rest);
    the results and the summary say which steps."""
    from mgsp_core.structure.linear import transmissibility
    from mgsp_core.structure.modal import modal_transmissibility

    base = SweepSettings(preset="test", fills=(0.25,), inputs=("z",), excitation="stepped",
                         frequencies_hz=(10.0, 15.0, 40.0), settle_s=0.02, measure_s=0.02, settle_tolerance=0.0,
                         transition_s=0.01, output_interval_s=1e-4, amplitude_m=3e-4,
                         parameters={"representative_cells": 7, "particle_youngs_modulus": 6e7}, jobs=1)
    locked = dataclasses.replace(base, locked_steps=True).validated()
    (case, r), = run_sweep(locked, tmp_path / "locked", cache_dir=cache, progress=False).items()
    (_, alone), = run_sweep(dataclasses.replace(base, frequencies_hz=(40.0,)).validated(), tmp_path / "alone",
                            cache_dir=cache, progress=False).items()
    np.testing.assert_array_equal(r["frequency"], [10.0, 15.0, 40.0])
    np.testing.assert_array_equal(r["step_locked"], [True, True, False])
    rm = locked_bed_model(case.parameters(locked))[0]
    np.testing.assert_array_equal(r["H"][:, :2], modal_transmissibility(rm, [10.0, 15.0])[:, AXES.index("z"), :])
    reference = transmissibility(rm, [10.0, 15.0])[:, AXES.index("z"), :]
    np.testing.assert_allclose(r["H"][:, :2], reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    np.testing.assert_array_equal(r["H"][:, 2:], alone["H"])
    assert r["simulated_s"] == alone["simulated_s"] and np.all(r["step_dwell_s"][:2] == 0)
    ds = assemble({case: r}, locked)
    np.testing.assert_array_equal(ds["step_locked"].sel(fill=0.25, input="z"), [True, True, False])
    assert "Steps computed from the locked bed's linear model, not simulated (25 %: 2 of 3 steps" in \
        summary_table(ds)


def test_step_chunks_share_the_simulated_steps():
    """Runs of a case with locked steps: contiguous chunks whose simulated steps differ by at
    most one; without any simulated step (or without the mask), chunks of equal size."""
    from harness.presets import step_chunks

    f = np.array(PAPER.frequencies_hz)
    sim = (f >= 23.0) & (f <= 42.0)
    for runs in (2, 3):
        chunks = step_chunks(f, runs, sim)
        np.testing.assert_array_equal(np.concatenate(chunks), f)
        counts = [int(((np.asarray(c) >= 23.0) & (np.asarray(c) <= 42.0)).sum()) for c in chunks]
        assert max(counts) - min(counts) <= 1 and sum(counts) == sim.sum(), counts
    assert step_chunks(f, 2, np.zeros(f.size, dtype=bool)) == step_chunks(f, 2) == \
        [tuple(f[:14]), tuple(f[14:])]

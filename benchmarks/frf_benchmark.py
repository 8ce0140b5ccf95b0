"""Cost of one converged FRF (one stepped-sine case of the paper preset) and where it goes.

    python benchmarks/frf_benchmark.py [--fill 0.75] [--input z] [--steps 5,30,100]
                                       [--repeats 3] [--fmu] [--json FILE]

The case's stepped sine (the preset's dwell rule, or only the listed step frequencies) is
run on the coupled simulator directly, the master's loop of :func:`harness.stepped.
measure_stepped` around it, and timed part by part:

* initialisation: building the simulator (reduced model, packings from the disk cache,
  the 20 ms relaxation);
* DEM and structure: the simulator's steps, split by the cost of the structure's
  sub-steps alone (the same modal kernel with no particles, timed beside it);
* FMU exchange: what ``fmpy`` + ``pythonfmu`` add per communication step, measured on the
  FMU at zero fill (so the FMU's own structure stepping is in it) times the run's
  communication steps; with ``--fmu`` the case is also run through the FMU as the sweep runs
  it, and its wall time printed beside the estimate;
* settling: the share of the simulated time outside the windows the estimate uses (glides,
  settle dwells, the first half of each step's windows).

Printed: wall time (median and min-max over repeats), simulated seconds, particle-steps
(all particles, and those in awake cells), particle-steps per second, each share. The
machine is shared: compare runs made together. Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.case_design import fmu_design  # noqa: E402
from harness.presets import PAPER, PAPER_OUTPUTS, apply_overrides  # noqa: E402
from harness.stepped import measure_stepped  # noqa: E402
from harness.sweep import Case  # noqa: E402
from mgsp_core.coupled import kernels as ck  # noqa: E402
from mgsp_core.coupled.simulator import CoupledSimulator  # noqa: E402
from mgsp_core.interface import AXES  # noqa: E402


def spread(xs) -> dict:
    xs = sorted(xs)
    return {"median": statistics.median(xs), "min": xs[0], "max": xs[-1], "n": len(xs)}


def structure_substep_s(sim: CoupledSimulator, n_sub: int, h: float, repeats: int = 400) -> float:
    """Wall time of one sub-step of the modal kernel with no particles [s]."""
    disc, half = sim._disc(h / n_sub)
    state = [a.copy() for a in (sim.base, sim.clock, sim.q, sim.qd, sim.wrench, sim.ledger)]
    inp = np.zeros((3, 6))

    def once():
        ck.comm_step(h, n_sub, disc, half, sim._model, inp, *state[:5], sim.q_eq, sim.wrench_eq,
                     state[5], None, None, None, sim.rm.ref_m, np.zeros(4), np.zeros_like(sim._work),
                     np.zeros(24))

    once()
    t0 = time.perf_counter()
    for _ in range(repeats):
        once()
    return (time.perf_counter() - t0) / repeats / n_sub


def run_direct(settings, case: Case) -> dict:
    """One stepped-sine case on the simulator; timings, counts and the per-step estimates."""
    a = case.input
    axis = AXES.index(a)
    parameters = case.parameters(settings)
    t0 = time.perf_counter()
    sim = CoupledSimulator(fmu_design(case.parameters(settings)))
    t_init = time.perf_counter() - t0
    bed = sim.bed
    counts = np.diff(bed.arrays.cell_start) if bed is not None else np.zeros(0, dtype=int)
    tally = {"steps": 0, "awake_particle_steps": 0.0, "sim_s": 0.0, "substeps": 0, "simulated_s": 0.0}
    base = np.zeros((3, 6))

    def advance(u, h):
        n_sub = sim.substeps(h)
        m = u.shape[1]
        y = np.empty((6, m))
        t_a = time.perf_counter()
        for k in range(m):
            base[:, axis] = u[:, k]
            y[:, k] = sim.step(h, base)[:6]
            if bed is not None:
                tally["awake_particle_steps"] += n_sub * float(counts[bed.arrays.sleep == 0].sum())
        tally["sim_s"] += time.perf_counter() - t_a
        tally["steps"] += m
        tally["substeps"] += m * n_sub
        tally["simulated_s"] += m * h
        return y

    judged = [AXES.index(o) for o in PAPER_OUTPUTS[a]]
    rule = settings.case_dwell_rule(parameters, a, settings.amplitude(a))
    t1 = time.perf_counter()
    rec = measure_stepped(advance, np.zeros(6), settings.run_order(),
                          lambda f: settings.communication_step(parameters, f), settings.amplitude(a), rule, judged)
    t_run = time.perf_counter() - t1
    measured = float(np.sum(np.diff(rec.measure_slices, axis=1)[:, 0] * rec.interval_s))
    h = float(rec.interval_s.min())
    t_sub = structure_substep_s(sim, sim.substeps(h), h)
    return {"init_s": t_init, "run_s": t_run, "step_calls_s": tally["sim_s"], "communication_step_s": h,
            "comm_steps": tally["steps"], "simulated_s": tally["simulated_s"], "measured_s": measured,
            "particles": int(counts.sum()), "dem_substeps": tally["substeps"],
            "awake_particle_steps": tally["awake_particle_steps"],
            "structure_s": t_sub * tally["substeps"], "dwell_s": rec.dwell_s.tolist(),
            "settled": rec.settled.tolist()}


def fmu_exchange_per_step(settings, case: Case, n: int = 4000) -> float:
    """Wall time per communication step of the FMU at zero fill through fmpy [s]."""
    from harness.master import FmuMaster, ensure_fmu

    master = FmuMaster(ensure_fmu())
    a = case.input
    params = {**case.parameters(settings), "fill_fraction": 0.0}
    advance, _ = master.stepper([f"base_{a}", f"base_v{a}", f"base_a{a}"], ["payload_z"], params)
    u, h = np.zeros((3, n)), settings.output_interval_s
    advance(u[:, :100], h)
    t0 = time.perf_counter()
    advance(u, h)
    return (time.perf_counter() - t0) / n


def run_fmu(settings, case: Case) -> float:
    """Wall time of the case through the FMU as the sweep runs it [s]."""
    from harness.sweep import run_case

    t0 = time.perf_counter()
    run_case(case, settings)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--fill", type=float, default=0.75)
    p.add_argument("--input", default="z", choices=AXES)
    p.add_argument("--steps", help="step frequencies [Hz], comma-separated (default: the preset's)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a preset setting or FMU parameter (as mgsp sweep --set)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--fmu", action="store_true", help="also run the case through the FMU (once)")
    p.add_argument("--json", help="write the raw figures here")
    a = p.parse_args(argv)
    from harness.presets import parse_assignment

    overrides = dict(parse_assignment(s) for s in a.set)
    if a.steps:
        overrides["frequencies_hz"] = a.steps
    settings = apply_overrides(PAPER, overrides).validated()
    case = Case(fill=a.fill, input=a.input, grid=())
    runs = [run_direct(settings, case) for _ in range(a.repeats)]
    exchange = fmu_exchange_per_step(settings, case)
    r = runs[0]
    total = [x["init_s"] + x["run_s"] for x in runs]
    wall = spread(total)
    dem = spread([x["step_calls_s"] - x["structure_s"] for x in runs])
    struct = spread([x["structure_s"] for x in runs])
    init = spread([x["init_s"] for x in runs])
    master_loop = spread([x["run_s"] - x["step_calls_s"] for x in runs])
    exch = exchange * r["comm_steps"]
    est_fmu = wall["median"] + exch
    ps = r["particles"] * r["dem_substeps"]
    print(f"case: fill {100 * a.fill:g} %, input {a.input}, {len(settings.frequencies_hz)} steps "
          f"{min(settings.frequencies_hz):g}-{max(settings.frequencies_hz):g} Hz, "
          f"{r['particles']} particles, shortest communication step {r['communication_step_s']:.4g} s")
    print(f"wall time (simulator, {a.repeats} runs): median {wall['median']:.1f} s "
          f"(min {wall['min']:.1f}, max {wall['max']:.1f})")
    print(f"simulated {r['simulated_s']:.2f} s ({r['comm_steps']} communication steps, "
          f"{r['dem_substeps']} DEM steps); settling {100 * (1 - r['measured_s'] / r['simulated_s']):.0f} % "
          f"of it (outside the estimate's windows)")
    print(f"particle-steps {ps:.3g} (awake {r['awake_particle_steps']:.3g}, "
          f"{100 * r['awake_particle_steps'] / max(ps, 1):.0f} %); "
          f"{ps / max(dem['median'], 1e-9):.3g} per second of DEM time, "
          f"{r['awake_particle_steps'] / max(dem['median'], 1e-9):.3g} awake")
    shares = {"initialisation": init["median"], "DEM (particles)": dem["median"],
              "structure sub-steps": struct["median"], "master loop and estimates": master_loop["median"],
              "FMU exchange (estimated)": exch}
    print(f"estimated wall time through the FMU: {est_fmu:.1f} s; shares:")
    for k, v in shares.items():
        print(f"  {k:28s} {v:9.1f} s  {100 * v / est_fmu:5.1f} %")
    print(f"  (FMU exchange: {1e6 * exchange:.1f} us per communication step at zero fill)")
    out = {"runs": runs, "wall_s": wall, "fmu_exchange_per_step_s": exchange, "shares_s": shares}
    if a.fmu:
        out["fmu_wall_s"] = run_fmu(settings, case)
        print(f"through the FMU (one run): {out['fmu_wall_s']:.1f} s")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

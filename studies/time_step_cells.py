"""Is the DEM time step converged? The shaken-cell study over a decade of the step.

    python studies/time_step_cells.py [--jobs 2] [--duration 1.0] [--seeds 0,1]
                                      [--safeties 0.05,0.1,...] [--cases 0,3] [--out FILE]

The standard particle-damper experiment (:func:`mgsp_core.particles.cell_experiment.run_cell_experiment`,
a patch of 7 cells of the built-in honeycomb shaken at 30 Hz, the design's 2e9 Pa) with the DEM
step set to a fraction of the shorter of the Rayleigh and Hertz times from 0.05 to 0.5 (a
decade; 0.3 is the automatic step since this study, 0.1 the one before it, 0.5 the largest
the design accepts), for the beds of
``studies/modulus_cells.py`` and two packing seeds each. Reported per case: the mean dissipated
power over the second half [mW], its change against the smallest step, and the spread of the
two seeds at the smallest step (the chaotic bed's own scatter, the yardstick a step change
is measured against).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from modulus_cells import CASES, CELLS, FREQUENCY_HZ  # the same beds (this folder is on the path)

#: DEM step / min(Rayleigh time, Hertz time at 1 m/s) [-]
SAFETIES = (0.05, 0.1, 0.2, 0.3, 0.5)


def run_one(args):
    safety, seed, fill, axis, amplitude, duration = args
    from mgsp_core.config import default_design
    from mgsp_core.particles.bed import choose_time_step
    from mgsp_core.particles.cell_experiment import CellExperiment, run_cell_experiment

    d = default_design()
    ts = choose_time_step(d.particles)
    dt = safety * min(ts.rayleigh_s, ts.hertz_s)
    d = dataclasses.replace(d, particles=dataclasses.replace(d.particles, time_step_s=dt, seed=seed))
    t0 = time.perf_counter()
    res = run_cell_experiment(d, CellExperiment(fill_fraction=fill, axis=axis, amplitude_m=amplitude,
                                                frequency_hz=FREQUENCY_HZ, duration_s=duration,
                                                cells=CELLS))
    return dict(safety=safety, seed=seed, case=(fill, axis, amplitude), power=res.mean_dissipated_power_w,
                dt=dt, wall=time.perf_counter() - t0,
                residual=res.ledger_residual_j / max(abs(res.input_work_j), 1e-300))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--duration", type=float, default=1.0, help="shaking time per run [s]")
    p.add_argument("--seeds", default="0,1", help="packing seeds, comma-separated")
    p.add_argument("--safeties", default=",".join(f"{s:g}" for s in SAFETIES),
                   help="DEM step / min(Rayleigh, Hertz time), comma-separated, the first the reference")
    p.add_argument("--cases", help="indices into CASES, comma-separated (default all)")
    p.add_argument("--out", help="write the Markdown table here too")
    a = p.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",")]
    safeties = tuple(float(s) for s in a.safeties.split(","))
    chosen = CASES if a.cases is None else tuple(CASES[int(k)] for k in a.cases.split(","))
    jobs = [(s, seed, *c, a.duration) for c in chosen for s in safeties for seed in seeds]
    jobs.sort(key=lambda j: -j[2] / j[0])  # slowest first
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    wall = time.perf_counter() - t0
    res = {(r["case"], r["safety"], r["seed"]): r for r in rows}
    g = 9.80665
    lines = ["| fill | axis | amplitude | peak wall acc. | seed | "
             + " | ".join(f"{s:g} ({1e6 * rows[0]['dt'] / rows[0]['safety'] * s:.3g} us)" for s in safeties) + " |",
             "|---|---|---|---|---|" + "---|" * len(safeties)]
    for c in chosen:
        fill, ax, amp = c
        acc = (2 * math.pi * FREQUENCY_HZ) ** 2 * amp / g
        for seed in seeds:
            ref = res[(c, safeties[0], seed)]["power"]
            cells = [f"{1e3 * ref:.4g} mW"] + [
                f"{1e3 * res[(c, s, seed)]['power']:.4g} ({100 * (res[(c, s, seed)]['power'] / ref - 1):+.1f} %)"
                for s in safeties[1:]]
            lines.append(f"| {100 * fill:g} % | {ax} | {1e3 * amp:g} mm | {acc:.1f} g | {seed} | "
                         + " | ".join(cells) + " |")
    lines.append("")
    if len(seeds) > 1:
        spreads = []
        for c in chosen:
            pw = [res[(c, safeties[0], s)]["power"] for s in seeds]
            spreads.append(f"{100 * (max(pw) - min(pw)) / min(pw):.1f} %")
        lines.append("Seed spread at the smallest step, per case in the order above: " + ", ".join(spreads) + ".")
    lines.append("Largest energy-ledger residual per step fraction, of the input work: " + ", ".join(
        f"{s:g}: {max(abs(r['residual']) for r in rows if r['safety'] == s):.1e}" for s in safeties) + ".")
    lines.append(f"Largest energy-ledger residual: {max(abs(r['residual']) for r in rows):.1e} of the input work. "
                 f"Wall time {wall:.0f} s on {a.jobs} processes ({sum(r['wall'] for r in rows):.0f} s summed), "
                 f"{a.duration:g} s shaken per run, {CELLS} cells, {FREQUENCY_HZ:g} Hz.")
    walls = {s: sum(r["wall"] for r in rows if r["safety"] == s) for s in safeties}
    lines.append("Wall time per step fraction (summed over cases and seeds): "
                 + ", ".join(f"{s:g}: {w:.0f} s" for s, w in walls.items()) + ".")
    text = "\n".join(lines)
    print(text)
    if a.out:
        Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

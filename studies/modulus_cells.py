"""Is the softened particle modulus converged? The shaken-cell study over a decade and more.

    python studies/modulus_cells.py [--jobs 2] [--duration 0.5] [--out docs/studies/modulus-cells.md]

The standard particle-damper experiment (:func:`mgsp_core.particles.cell_experiment.run_cell_experiment`,
a patch of 7 cells of the built-in honeycomb shaken sinusoidally at 30 Hz, the DEM step chosen
automatically from the Hertz and Rayleigh times of each modulus) at particle Young's moduli from
6e7 Pa (the presets' softened value) to 2e10 Pa, for beds across fill fractions and levels (from
just above lift-off to 7 g, vertical and horizontal). Reported per case: the mean dissipated power
over the second half [mW] and its change against the stiffest modulus. A modulus is converged
for a case when a decade's stiffening moves the power by less than the spread a case's own
packing seed gives (5 %).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

MODULI_PA = (6e7, 2e8, 6e8, 2e9, 6e9, 2e10)
#: (fill fraction, axis, amplitude [m]) at 30 Hz: peak wall acceleration (2 pi 30)^2 A
CASES = ((0.25, "z", 0.5e-3), (0.25, "z", 2.0e-3), (0.75, "z", 1.1e-3), (0.75, "x", 1.1e-3),
         (0.93, "z", 1.1e-3))
FREQUENCY_HZ = 30.0
CELLS = 7


def run_one(args):
    modulus, fill, axis, amplitude, duration = args
    from mgsp_core.config import default_design
    from mgsp_core.particles.cell_experiment import CellExperiment, run_cell_experiment

    d = default_design()
    d = dataclasses.replace(d, particles=dataclasses.replace(d.particles, youngs_modulus_pa=modulus))
    t0 = time.perf_counter()
    res = run_cell_experiment(d, CellExperiment(fill_fraction=fill, axis=axis, amplitude_m=amplitude,
                                                frequency_hz=FREQUENCY_HZ, duration_s=duration,
                                                cells=CELLS))
    return (modulus, fill, axis, amplitude, res.mean_dissipated_power_w, res.settings["time_step_s"],
            res.particle_steps, time.perf_counter() - t0,
            res.ledger_residual_j / max(abs(res.input_work_j), 1e-300))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--duration", type=float, default=0.5, help="shaking time per run [s]")
    p.add_argument("--out", help="write the Markdown table here too")
    a = p.parse_args(argv)
    jobs = [(m, f, ax, amp, a.duration) for f, ax, amp in CASES for m in MODULI_PA]
    jobs.sort(key=lambda j: -j[0] * (1 + j[1]))  # slowest first
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    wall = time.perf_counter() - t0
    power = {(r[1], r[2], r[3], r[0]): r for r in rows}
    g = 9.80665
    lines = ["| fill | axis | amplitude | peak wall acc. | " + " | ".join(f"{m:.0e} Pa" for m in MODULI_PA) + " |",
             "|---|---|---|---|" + "---|" * len(MODULI_PA)]
    for f, ax, amp in CASES:
        ref = power[(f, ax, amp, MODULI_PA[-1])][4]
        cells = []
        for m in MODULI_PA:
            pw = power[(f, ax, amp, m)][4]
            cells.append(f"{1e3 * pw:.3g} mW" + ("" if m == MODULI_PA[-1] else f" ({100 * (pw / ref - 1):+.1f} %)"))
        acc = (2 * math.pi * FREQUENCY_HZ) ** 2 * amp / g
        lines.append(f"| {100 * f:g} % | {ax} | {1e3 * amp:g} mm | {acc:.1f} g | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("DEM step per modulus: " + ", ".join(
        f"{m:.0e} Pa {1e6 * power[(CASES[0][0], CASES[0][1], CASES[0][2], m)][5]:.3g} us" for m in MODULI_PA) + ".")
    lines.append(f"Largest energy-ledger residual: {max(abs(r[8]) for r in rows):.1e} of the input work. "
                 f"Wall time {wall:.0f} s on {a.jobs} processes ({sum(r[7] for r in rows):.0f} s summed), "
                 f"{a.duration:g} s shaken per run, {CELLS} cells, {FREQUENCY_HZ:g} Hz.")
    text = "\n".join(lines)
    print(text)
    if a.out:
        Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Where the coupled simulator's time goes at the FMU's defaults: all of a step, or the structure.

    python benchmarks/coupled_share.py [--fill 0.93] [--cells 19] [--repeats 3] [--steps 300]

The FMU's default design at the given fill (and number of representative cells), driven as the FMU is by a 30 Hz,
1e-4 m base Z sine from rest (:class:`harness.excitation.ContinuousSine`, a 20 ms C2 taper)
at a 1e-4 s communication step. After `--steps`
communication steps of warm-up, `--repeats` runs of `--steps` steps each are timed; then the
structure's sub-steps alone (the same modal kernel with no particles,
``frf_benchmark.structure_substep_s``). Both are printed as wall seconds per simulated second.
What the coupled steps take beyond the structure's is the DEM's, coupling included. Set
NUMBA_NUM_THREADS to fix the threads; with more than one, the simulator's thread choice
decides (its steps in each mode are printed). Nothing here is a test.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from frf_benchmark import structure_substep_s  # noqa: E402

from harness.case_design import fmu_design  # noqa: E402
from harness.excitation import ContinuousSine  # noqa: E402
from mgsp_core.coupled.simulator import CoupledSimulator  # noqa: E402

H, F, AMPLITUDE, RAMP = 1e-4, 30.0, 1e-4, 0.02


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fill", type=float, default=0.93)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--cells", type=int, default=None, help="representative cells (default the FMU's)")
    a = ap.parse_args(argv)
    sim = CoupledSimulator(fmu_design({"fill_fraction": a.fill} | (
        {} if a.cells is None else {"representative_cells": a.cells})))
    n_sub = sim.substeps(H)
    sine = ContinuousSine(F, H, AMPLITUDE, ramp_s=RAMP).dwell((a.repeats + 1) * a.steps * H)
    z = np.vstack([sine.displacement, sine.velocity, sine.acceleration])
    base = np.zeros((3, 6))

    def run(first):
        for k in range(first, first + a.steps):
            base[:, 2] = z[:, k]
            sim.step(H, base)

    run(0)
    walls = []
    for rep in range(a.repeats):
        t0 = time.perf_counter()
        run(a.steps * (rep + 1))
        walls.append((time.perf_counter() - t0) / (a.steps * H))
    structure = structure_substep_s(sim, n_sub, H) * n_sub / H
    print(f"{sim.bed.arrays.x.shape[0]} particles, DEM step {sim._dt_dem:.3g} s, {n_sub} sub-steps per "
          f"communication step")
    print(f"coupled steps: {statistics.median(walls):.1f} s wall per simulated second "
          f"(median of {a.repeats}, {min(walls):.1f}-{max(walls):.1f})")
    if sim.threads is not None:
        print(f"communication steps parallel / serial (thread choice): {sim.threads.steps[0]} / {sim.threads.steps[1]}")
    print(f"structure sub-steps alone: {structure:.2f} s wall per simulated second")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

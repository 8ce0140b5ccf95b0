"""Wall time of one stepped-sine FRF through the sweep, its steps in one or several runs.

    python benchmarks/single_frf.py [--fill 0.25] [--input z] [--steps 10,20,29,30,31,40]
                                    [--step-runs 2] [--jobs 2] [--set NAME=VALUE ...]

One case of the paper preset (its dwell rule; the listed steps; overrides as ``mgsp sweep
--set``) run by :func:`harness.sweep.run_sweep` into a fresh temporary directory, so nothing
is resumed; with ``--step-runs N`` its steps run as N independent runs on the workers at once
(:attr:`harness.presets.SweepSettings.step_runs`). Prints the wall time, the simulated time
and the direct peak on one line, the direct |H| of every step on the next. Time it from
outside, several runs against the other setting (the machine is shared); nothing here is a
test.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.presets import PAPER, apply_overrides, parse_assignment  # noqa: E402
from harness.sweep import run_sweep  # noqa: E402
from mgsp_core.interface import AXES  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--fill", type=float, default=0.25)
    p.add_argument("--input", default="z", choices=AXES)
    p.add_argument("--steps", default="10,20,29,30,31,40", help="step frequencies [Hz], comma-separated")
    p.add_argument("--step-runs", type=int, default=1)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    a = p.parse_args(argv)
    over = {"fills": (a.fill,), "inputs": (a.input,), "frequencies_hz": a.steps, "step_runs": a.step_runs,
            "jobs": a.jobs, **dict(parse_assignment(t) for t in a.set)}
    s = apply_overrides(PAPER, over).validated()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        (r,) = run_sweep(s, out, progress=False).values()
        wall = time.perf_counter() - t0
    k = AXES.index(a.input)
    h = np.abs(r["H"][k])
    print(f"{a.input}/{a.input} fill {a.fill:g}, {len(s.frequencies_hz)} steps in {a.step_runs} run(s) on "
          f"{a.jobs} worker(s): wall {wall:.1f} s, simulated {r['simulated_s']:.2f} s, peak {h.max():.4g} at "
          f"{r['frequency'][int(np.argmax(h))]:g} Hz")
    print("steps: " + ", ".join(f"{f:g} Hz {v:.5g}" for f, v in zip(r["frequency"], h)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

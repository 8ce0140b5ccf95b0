"""How long may a stepped sine's communication step be at each step frequency?

    python studies/step_size.py [--inputs z,x,rx,rz]      # about 4 min per input on one core

The coupled simulator at zero fill (the design's own damping, 1/600) is driven on one input
axis by a sine of 1e-5 m (or rad) with a 0.1 s start taper, for 0.6 s, at communication
steps h with f h from 2e-3 to 1.2e-2; the fundamental of the direct output over the last
0.2 s, over that of the input, is compared with the same run at h = 2 us. Both runs carry the
same start transient, so their difference is the step's own error: the base motion
extrapolated over each step (Taylor series, the jerk and snap of the quadratic through the
last three steps' starting accelerations; until 2026-12-24 the jerk of the line through the
last two, whose error went as (f h)^2 instead of (f h)^3). Prints a
Markdown table of ``|H_h / H_2us - 1|`` per frequency and f h (docs/studies/step-size.md
holds a run); python-control's steady |H| is printed beside it for scale.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from harness.excitation import ContinuousSine
from harness.frf import fundamental
from mgsp_core.config import default_design
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.interface import AXES
from mgsp_core.structure.linear import transmissibility
from mgsp_core.structure.modal import reduced_model

FREQUENCIES_HZ = (10.0, 30.0, 60.0, 100.0, 300.0)
FH = (2e-3, 4e-3, 6e-3, 8e-3, 1.2e-2)
REFERENCE_STEP_S, AMPLITUDE, RECORD_S, FIT_S, RAMP_S = 2e-6, 1e-5, 0.6, 0.2, 0.1


def response(design, rm, axis: int, f: float, h: float) -> complex:
    """Direct output's fundamental over the input's over the last FIT_S [-] at step h [s]."""
    sim = CoupledSimulator(design, rm)
    block = ContinuousSine(f, h, AMPLITUDE, "displacement", RAMP_S).dwell(RECORD_S)
    y = sim.drive_axis(h, axis, np.vstack([block.displacement, block.velocity, block.acceleration]))
    t = block.time
    w = t >= RECORD_S - FIT_S
    return fundamental(t[w] + h, y[axis, w], f)[0] / fundamental(t[w], block.displacement[w], f)[0]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--inputs", default="z,x,rx,rz", help="input axes, comma-separated")
    a = p.parse_args(argv)
    design = default_design()
    design = dataclasses.replace(design, particles=dataclasses.replace(design.particles, fill_fraction=0.0))
    rm = reduced_model(design)
    print("| input | f [Hz] | steady |H| | " + " | ".join(f"f h = {fh:g}" for fh in FH) + " |")
    print("|---|---|---|" + "---|" * len(FH))
    for name in a.inputs.split(","):
        axis = AXES.index(name)
        steady = np.abs(transmissibility(rm, np.asarray(FREQUENCIES_HZ))[axis, axis])
        for f, exact in zip(FREQUENCIES_HZ, steady):
            ref = response(design, rm, axis, f, REFERENCE_STEP_S)
            errors = [abs(response(design, rm, axis, f, fh / f) / ref - 1.0) for fh in FH]
            print(f"| {name} | {f:g} | {exact:.4g} | " + " | ".join(f"{e:.2g}" for e in errors) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

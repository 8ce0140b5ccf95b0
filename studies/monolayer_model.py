"""A rolling monolayer as an added mass, beside the empty platform and the locked bed.

    python studies/monolayer_model.py --input x --fill 0.25

Prints the direct transmissibility at the paper steps of three linear models of the case's
design: the empty platform, the rolling bed (`mgsp_core.particles.bed.rolling_bed_model`:
the bed whole vertically, 2/7 of it sideways, as spheres rolling without slip) and the
locked bed (`locked_bed_design`). Recorded in docs/studies/speed-levers.md (twenty-first
session) against a whole simulated case.
"""

import argparse
import dataclasses

import numpy as np

from harness.case_design import fmu_design
from harness.presets import PAPER, PAPER_STEPS_HZ
from harness.sweep import Case
from mgsp_core.interface import AXES
from mgsp_core.particles.bed import locked_bed_design, rolling_bed_model
from mgsp_core.structure.modal import modal_transmissibility, reduced_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", default="x", choices=AXES)
    ap.add_argument("--fill", type=float, default=0.25)
    a = ap.parse_args()
    design = fmu_design(Case(a.input, a.fill).parameters(PAPER))
    empty = dataclasses.replace(design, particles=dataclasses.replace(design.particles, fill_fraction=0.0))
    f = np.array(PAPER_STEPS_HZ)
    k = AXES.index(a.input)
    models = {"empty": reduced_model(empty), "rolling": rolling_bed_model(design),
              "locked": reduced_model(locked_bed_design(design))}
    h = {name: np.abs(modal_transmissibility(rm, f)[k, k]) for name, rm in models.items()}
    for i, fi in enumerate(f):
        print(f"{fi:g} Hz: " + ", ".join(f"{name} {v[i]:.6g}" for name, v in h.items()))


if __name__ == "__main__":
    main()

"""The paper preset's stepped sine on a locked bed's structure alone, against its exact steady state.

    python studies/locked_estimate.py --input rx --fill 0.93 --frequencies 5,10,15,20,23,42,55,75,100,150,220,300

Drives the structural model of the case's locked bed (`locked_bed_design`: the particles as a
rigid added mass, no DEM, linear) with the paper preset's dwell rule, steps and communication
steps, from rest at the lowest step, and prints each step's estimated direct transmissibility
against the locked bed's modal sum (what `SweepSettings.locked` takes for a locked step), its
dwell and its standard error. Recorded in docs/studies/speed-levers.md (twentieth session).
"""

import argparse

import numpy as np

from harness.case_design import fmu_design, locked_bed_model
from harness.frf import stepped_sine_frf
from harness.presets import PAPER, PAPER_OUTPUTS, apply_overrides
from harness.stepped import measure_stepped
from harness.sweep import Case
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.interface import AXES
from mgsp_core.particles.bed import locked_bed_design
from mgsp_core.structure.modal import modal_transmissibility


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", default="rx", choices=AXES)
    ap.add_argument("--fill", type=float, default=0.93)
    ap.add_argument("--frequencies", default="5,10,15,20,23,42,55,75,100,150,220,300", help="steps [Hz]")
    a = ap.parse_args()
    s = apply_overrides(PAPER, {"fills": (a.fill,), "inputs": (a.input,),
                                "frequencies_hz": a.frequencies}).validated()
    case = Case(a.input, a.fill)
    parameters = case.parameters(s)
    design = fmu_design(parameters)
    sim = CoupledSimulator(locked_bed_design(design))
    k = AXES.index(a.input)
    base = np.zeros((3, 6))

    def advance(u, h):
        out = np.empty((6, u.shape[1]))
        for i in range(u.shape[1]):
            base[:, k] = u[:, i]
            out[:, i] = sim.step(h, base)[:6]
        return out

    amplitude, kind = s.base_amplitude(a.input, case.level, design.top_platform.radius_m)
    rec = measure_stepped(advance, np.zeros(6), s.run_order(), lambda f: s.communication_step(parameters, f),
                          amplitude, s.dwell_rule(modes_hz=()), [AXES.index(o) for o in PAPER_OUTPUTS[a.input]],
                          amplitude_kind=kind)
    ex = rec.excitation
    est = stepped_sine_frf(ex.time, ex.displacement, np.vstack(rec.outputs), rec.step_frequency,
                           rec.measure_slices, rec.lines_hz)
    exact = modal_transmissibility(locked_bed_model(parameters)[0], est.frequency)[:, k, :]
    for i, f in enumerate(est.frequency):
        e, x = abs(est.H[k, i]), abs(exact[k, i])
        print(f"{f:g} Hz: estimate {e:.6g}, locked bed {x:.6g}, {e / x - 1:+.2e}; "
              f"dwell {rec.dwell_s[i]:.3f} s, standard error {rec.uncertainty[i]:.2e}")


if __name__ == "__main__":
    main()

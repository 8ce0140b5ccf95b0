"""How well does the stepped sine's dwell rule reach the steady state? A linear check.

    python studies/stepped_dwell_linear.py          # about 7 min on one core

The paper preset's stepped sine (its 28 steps, least settle and window, tolerance and
longest dwell) drives the linear reduced model of the built-in design (Z input to Z
output, no particles, the structural damping ratio set to zeta) as the FMU would be
driven: a discrete state-space model (bilinear at the communication step) behind the same
``advance`` interface. Each step's estimate is compared with the exact steady-state
transmissibility (python-control). Rules compared: one window after the least settle
(fixed dwell, tolerance 0), the preset's rule, and its tolerance halved. Then, for the
preset's rule at the smallest zeta, each step: its dwell, whether it settled, the lines
fitted and its error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal

from harness.frf import stepped_sine_frf
from harness.presets import PAPER
from harness.stepped import measure_stepped
from mgsp_core.config import default_design
from mgsp_core.structure.linear import displacement_system, transmissibility
from mgsp_core.structure.modal import reduced_model

ZETAS = (0.05, 0.02, 1.0 / 600.0)


def z_advance(rm, h):
    """``advance(u, h) -> y`` of the model's Z/Z path discretised at `h` [s] (the one interval
    it is run at), output one sample after the input."""
    ss = displacement_system(rm)
    a, b, c, d, _ = signal.cont2discrete((np.asarray(ss.A), np.asarray(ss.B)[:, [2]],
                                          np.asarray(ss.C)[[2], :], np.asarray(ss.D)[[2]][:, [2]]),
                                         h, method="bilinear")
    state = np.zeros(a.shape[0])
    b, c, d = b[:, 0], c[0], d[0, 0]

    def advance(u, _h):
        nonlocal state
        y = np.empty(u.shape[1])
        for k, x in enumerate(u[0]):
            y[k] = c @ state + d * x
            state = a @ state + b * x
        return y[None, :]

    return advance


def main():
    design = default_design()
    steps = np.asarray(PAPER.frequencies_hz)
    h = PAPER.output_interval_s
    rules = {"fixed": dataclasses.replace(PAPER, settle_tolerance=0.0),
             "preset": PAPER,
             "tolerance / 2": dataclasses.replace(PAPER, settle_tolerance=PAPER.settle_tolerance / 2)}
    print("| zeta | rule | record [s] | peak / exact | largest step error | steps settled | "
          "largest error of a settled step |")
    print("|---|---|---|---|---|---|---|")
    for zeta in ZETAS:
        rm = reduced_model(dataclasses.replace(
            design, structure=dataclasses.replace(design.structure, damping_ratio=zeta)))
        exact = transmissibility(rm, steps)[2, 2]
        for name, s in rules.items():
            rec = measure_stepped(z_advance(rm, h), [0.0], steps, h, PAPER.amplitude_m, s.dwell_rule(modes_hz=()), [0])
            est = stepped_sine_frf(rec.excitation.time, rec.excitation.displacement, rec.outputs,
                                   steps, rec.measure_slices, rec.lines_hz)
            measured = est.H[0] * np.exp(2j * np.pi * steps * h)  # undo the one-sample lag
            err = np.abs(measured / exact - 1.0)
            k = int(err.argmax())
            if s.settle_tolerance > 0:
                settled = f"{int(rec.settled.sum())} / {steps.size}"
                good = np.where(rec.settled, err, 0.0)
                worst = f"{100 * good.max():.2g} % at {steps[good.argmax()]:g} Hz"
            else:
                settled = worst = "(no test)"
            print(f"| {zeta:.4g} | {name} | {rec.excitation.time[-1]:.1f} | "
                  f"{np.abs(measured).max():.4g} / {np.abs(exact).max():.4g} | "
                  f"{100 * err[k]:.2g} % at {steps[k]:g} Hz | {settled} | {worst} |")
            if zeta == min(ZETAS) and s is PAPER:
                per_step = (rec, err)
    rec, err = per_step
    print(f"\nPer step, the preset's rule at zeta = {min(ZETAS):.4g}:\n")
    print("| step [Hz] | dwell [s] | settled | lines [Hz] | error |")
    print("|---|---|---|---|---|")
    for f, dwell, settled, lines, e in zip(steps, rec.dwell_s, rec.settled, rec.lines_hz, err):
        found = ", ".join(f"{x:.2f}" for x in lines[np.isfinite(lines)]) or "-"
        print(f"| {f:g} | {dwell:.2f} | {'yes' if settled else 'no'} | {found} | {100 * e:.2g} % |")


if __name__ == "__main__":
    main()

"""Does a resonant step's steady state depend on the path to it? Up against down, with long dwells.

    python studies/sweep_direction.py [--fill 0.93] [--input rz] [--frequency 28]
                                      [--below 25] [--above 31.5] [--repeats 8] [--cells 7] [--seed 0]
                                      # about 21 min on two cores (the defaults)

The paper preset's stepped sine and dwell rule on the coupled simulator (as the FMU runs it),
at the preset's level, two paths to one step frequency, run at once in two processes: up
from rest at `--below` and down from rest at `--above`, in the preset's 0.5 Hz steps. At the
step frequency the step is then repeated `--repeats` times, each repeat dwelling until the
rule calls it settled, so that the two paths are followed on at that frequency. Printed: every
step's value and dwell, and over the whole time at the step frequency, the mean and the scatter
of the per-window transmissibility of the input's own payload axis in 1 s blocks; and for
each step of at least 10 windows, how often the rule's two tests (standard error and drift
within the tolerance, :func:`harness.stepped.window_statistics`) held over its windows,
recomputed with the fundamental alone (as the rule fits it where no line is found, at the
resonant steps).
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from harness.case_design import fmu_design
from harness.frf import stepped_sine_frf
from harness.presets import PAPER, PAPER_OUTPUTS
from harness.stepped import MIN_WINDOWS, measure_stepped, window_statistics
from harness.sweep import Case
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.interface import AXES


def path(args, frequencies):
    """(step frequencies in run order, their |H| of the input's own axis, dwells [s], settled,
    per-window (start [s], |H|) at the last frequency from its first step on, per step the
    fractions of the rule's checks at which its standard error and its drift were within the
    tolerance (nan below 10 windows))."""
    fill, axis, cells, seed = args
    s = dataclasses.replace(PAPER, fills=(fill,), inputs=(axis,),
                            parameters={"representative_cells": cells, "seed": seed}).validated()
    parameters = Case(axis, fill).parameters(s)
    col = AXES.index(axis)
    judged = [AXES.index(o) for o in PAPER_OUTPUTS[axis]]
    f = np.asarray(frequencies, dtype=float)
    rule = s.dwell_rule(f, modes_hz=())
    sim = CoupledSimulator(fmu_design(Case(axis, fill).parameters(s)))
    rec = measure_stepped(lambda u, h: sim.drive_axis(h, col, u), np.zeros(6), f,
                          lambda g: s.communication_step(parameters, g), s.amplitude(axis), rule, judged)
    t, x, y = rec.excitation.time, rec.excitation.displacement, rec.outputs[col]
    est = stepped_sine_frf(t, x, y, rec.step_frequency, rec.measure_slices, rec.lines_hz)
    order = np.argsort(rec.measure_slices[:, 0], kind="stable")  # run order
    # the time at the last frequency: from the start of its first step (its settle included)
    first = order[list(rec.step_frequency[order]).index(f[-1])]
    h = rec.interval_s[first]  # every step at f[-1] has this interval
    start = rec.measure_slices[first, 1] - int(round(rec.dwell_s[first] / h))
    n = int(round(rule.measure_cycles[-1] / f[-1] / h))
    starts = np.arange(start, t.size - n + 1, n)
    at_f = stepped_sine_frf(t, x, y, np.full(starts.size, f[-1]), np.column_stack([starts, starts + n]))
    windows = np.column_stack([t[starts] - t[start], np.abs(at_f.H)])
    passing = []
    for i in order:
        stop, nw = rec.measure_slices[i, 1], int(rec.windows[i])
        length = (stop - rec.measure_slices[i, 0]) // (nw - nw // 2)
        bounds = stop - length * np.arange(nw, -1, -1)
        hw = stepped_sine_frf(t, x, rec.outputs[judged], np.full(nw, rec.step_frequency[i]),
                              np.column_stack([bounds[:-1], bounds[1:]])).H.T
        checks = np.array([window_statistics(hw[:m])[1:] for m in range(MIN_WINDOWS, nw + 1)])
        passing.append(tuple(np.mean(checks <= s.settle_tolerance, axis=0)) if nw >= 10 else (np.nan, np.nan))
    return (rec.step_frequency[order], np.abs(est.H[order]), rec.dwell_s[order], rec.settled[order],
            windows, passing)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fill", type=float, default=0.93)
    ap.add_argument("--input", default="rz", choices=AXES)
    ap.add_argument("--frequency", type=float, default=28.0, help="the step followed on [Hz]")
    ap.add_argument("--below", type=float, default=25.0, help="where the upward path starts from rest [Hz]")
    ap.add_argument("--above", type=float, default=31.5, help="where the downward path starts from rest [Hz]")
    ap.add_argument("--repeats", type=int, default=8, help="repeats of the step at --frequency")
    ap.add_argument("--cells", type=int, default=7, help="representative cells")
    ap.add_argument("--seed", type=int, default=0, help="seed of the particle packings")
    a = ap.parse_args(argv)
    f = a.frequency
    up = list(np.arange(a.below, f - 1e-9, 0.5)) + [f] * a.repeats
    down = list(np.arange(a.above, f + 1e-9, -0.5)) + [f] * a.repeats
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(path, [(a.fill, a.input, a.cells, a.seed)] * 2, [up, down]))
    print(f"{a.input} input, {100 * a.fill:g} % fill, {a.cells} cells, seed {a.seed}, the paper preset's rule; "
          f"{f:g} Hz repeated {a.repeats} times")
    for name, (freqs, mag, dwell, settled, windows, passing) in zip(("up", "down"), runs):
        print(f"\n{name}: " + ", ".join(f"{g:g} Hz {m:.3f} ({d:.2f} s{'' if ok else ', not settled'})"
                                       for g, m, d, ok in zip(freqs, mag, dwell, settled)))
        print("  checks passing (standard error, drift) at the steps of 10 windows or more: " + ", ".join(
            f"{g:g} Hz {p[0]:.0%} / {p[1]:.0%}" for g, p in zip(freqs, passing) if np.isfinite(p[0])))
        print(f"  at {f:g} Hz, per-window |H| in 1 s blocks from the step's start (mean, scatter):")
        for k in range(int(windows[-1, 0])):
            inside = windows[(windows[:, 0] >= k) & (windows[:, 0] < k + 1), 1]
            print(f"    {k:3d}-{k + 1:<3d} s  {inside.mean():8.3f}  {inside.std():7.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Why off-resonance steps dwell long: the suspension modes ring on after the glide.

    python studies/off_resonance_ringing.py [--fill 0.75] [--steps 30,36,42] [--cells 7]
                                            [--line-band 20,35]    # about 4 min on one core

The paper preset's stepped sine and dwell rule on the coupled simulator (as the FMU runs
it), Z input at the preset's 1e-4 m, the given steps. For each step, the payload's Z
response over the step is split into the fundamental at the step frequency and the rest;
the largest spectral line of the rest in `--line-band` is reported. Then each step's
measure windows are re-estimated after the fact, once as the dwell rule does (the
fundamental alone, :func:`harness.frf.fundamental`) and once with that line as a second
least-squares frequency, and for both: the window-to-window scatter of H, the estimate
over the second half of the windows, and after how many windows the preset's rule (standard
error and drift within its tolerance, at least four windows) would have stopped. The study
(docs/studies/off-resonance-ringing.md) was measured on the rule before it fitted lines
itself (commit 85fe6c7); since 59c7fa7 the rule does (harness.stepped), so the record's
off-resonance steps end after fewer windows and both re-estimates see only those.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from harness.case_design import fmu_design
from harness.frf import fundamental
from harness.presets import PAPER
from harness.stepped import MIN_WINDOWS, measure_stepped, window_statistics
from harness.sweep import Case
from mgsp_core.coupled.simulator import CoupledSimulator


def run(fill: float, steps: tuple, cells: int):
    """The stepped-sine record of a Z case on the simulator."""
    s = dataclasses.replace(PAPER, fills=(fill,), inputs=("z",), frequencies_hz=steps,
                            parameters={"representative_cells": cells}).validated()
    h = s.output_interval_s
    sim = CoupledSimulator(fmu_design(Case("z", fill).parameters(s)))
    return s, measure_stepped(lambda u, _h: sim.drive_axis(h, 2, u), np.zeros(6), s.run_order(), h, s.amplitude("z"), s.dwell_rule(modes_hz=()), [0, 1, 2])


def line_phasor(t, x, freqs):
    """Least-squares phasor at freqs[0] of x with sinusoids at every frequency in freqs [Hz]
    and an offset fitted together (a + i b for a sin + b cos, as harness.frf.fundamental)."""
    cols = [np.ones_like(t)]
    for f in freqs:
        cols += [np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)]
    c, *_ = np.linalg.lstsq(np.column_stack(cols), x, rcond=None)
    return c[1] + 1j * c[2]


def largest_line(t, x, f_step, band):
    """(frequency [Hz], amplitude, fundamental's amplitude) of the largest line in band of x
    once its fundamental at f_step is removed (amplitudes in x's unit)."""
    z, _ = fundamental(t, x, f_step)
    w = 2 * np.pi * f_step
    r = x - (z.real * np.sin(w * t) + z.imag * np.cos(w * t))
    r = r - r.mean()
    n = 8 * r.size  # zero-padded for a finer line frequency
    win = np.hanning(r.size)
    spec = np.abs(np.fft.rfft(r * win, n)) * 2 / win.sum()
    fr = np.fft.rfftfreq(n, t[1] - t[0])
    inside = (fr >= band[0]) & (fr <= band[1]) & (np.abs(fr - f_step) > 2.0)
    k = np.argmax(np.where(inside, spec, 0.0))
    return float(fr[k]), float(spec[k]), float(abs(z))


def stop_after(H, tol):
    """Windows after which the dwell rule's two tests (:func:`harness.stepped.window_statistics`)
    hold on the per-window estimates H, and the estimate there (None and the estimate over
    all windows where they never hold)."""
    for m in range(MIN_WINDOWS, H.size + 1):
        first, uncertainty, drift = window_statistics(H[:m, None])
        if uncertainty <= tol and drift <= tol:
            return m, H[first:m].mean()
    return None, H[H.size // 2:].mean()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fill", type=float, default=0.75)
    ap.add_argument("--steps", default="30,36,42")
    ap.add_argument("--cells", type=int, default=7)
    ap.add_argument("--line-band", default="20,35", help="where the ringing line is looked for [Hz]")
    a = ap.parse_args(argv)
    steps = tuple(float(v) for v in a.steps.split(","))
    band = tuple(float(v) for v in a.line_band.split(","))
    s, rec = run(a.fill, steps, a.cells)
    t, y, u = rec.excitation.time, rec.outputs[2], rec.excitation.displacement
    h = s.output_interval_s
    print(f"Z input, {100 * a.fill:g} % fill, {a.cells} cells, steps {a.steps} Hz: dwell "
          f"{np.round(rec.dwell_s, 2).tolist()} s, settled {rec.settled.tolist()}")
    prev = 0
    for i, f in enumerate(rec.step_frequency):
        start, stop = rec.measure_slices[i]
        nw = int(rec.windows[i])
        length = int(round((stop - start) / (nw - nw // 2)))
        first = stop - nw * length
        span = slice(prev, stop)
        prev = stop
        mid = (span.start + stop) // 2
        print(f"\nstep {f:g} Hz: {nw} windows of {length * h:.4f} s, dwell {rec.dwell_s[i]:.2f} s")
        lines = []
        for name, part in (("first", slice(span.start, mid)), ("second", slice(mid, stop))):
            fl, amp, fund = largest_line(t[part], y[part], f, band)
            lines.append(fl)
            print(f"  {name} half of the step: fundamental {fund:.3g} m; largest other line in "
                  f"{band[0]:g}-{band[1]:g} Hz: {amp:.3g} m at {fl:.2f} Hz ({amp / fund:.0%} of the fundamental)")
        ring = lines[-1]
        for label, freqs in (("fundamental alone (the dwell rule's)", [f]), (f"with the {ring:.2f} Hz line", [f, ring])):
            if len(freqs) > 1 and abs(ring - f) * length * h < 0.5:  # under half a cycle apart in a window
                print(f"  {label}: not separable from the step frequency in one window")
                continue
            H = np.array([line_phasor(t[w0:w0 + length], y[w0:w0 + length], freqs)
                          / line_phasor(t[w0:w0 + length], u[w0:w0 + length], freqs)
                          for w0 in range(first, stop, length)])
            full = H[nw // 2:].mean()
            m, at = stop_after(H, s.settle_tolerance)
            scatter = abs(H[nw // 2:].std(ddof=1)) / abs(full)
            when = (f"stops after {m} windows ({m * length * h:.2f} s measured), |H| {abs(at):.4f} "
                    f"({abs(at) / abs(full) - 1:+.2%})") if m else "does not stop within the windows run"
            print(f"  {label}: |H| {abs(full):.4f} over the second half of all {nw} windows, window "
                  f"scatter {scatter:.1%}; the {s.settle_tolerance:.0%} rule {when}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

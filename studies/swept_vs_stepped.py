"""Swept or stepped sine: which transmissibility peak does a particle damper converge to?

    python studies/swept_vs_stepped.py --out study-records        # about 40 min on 2 cores
    python studies/swept_vs_stepped.py --out study-records --report

Base Z input at 1e-4 m through the FMU (7 representative cells, particle modulus 6e7 Pa,
communication step 2e-5 s), fills 25 % and 93 %: the paper's linear sweep 5-300 Hz in
T = 4, 8, 16, 32 s with a 1 s tail, and a fixed-dwell stepped sine of 11 steps over the
resonance (30 settle + 10 measure cycles each; phase-continuous since the stepped sine
became so: the table in docs/harness.md was measured when each step restarted from rest). The records are kept (``OUT/*.npz``); the report
gives the Z/Z peak in 20-40 Hz by four estimates: H1 with tfestimate defaults, H1 over the
full record, a phase-locked least-squares fit to the sweep's own phase over 6-cycle windows
(a tracking filter, as a sine-sweep shaker controller uses), and the stepped sine's
fundamentals (the steady state).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from mgsp_core.interface import AXES

PARAMETERS = {"representative_cells": 7, "particle_youngs_modulus": 6e7}
H, AMPLITUDE, F_START, F_END = 2e-5, 1e-4, 5.0, 300.0
DURATIONS = (4.0, 8.0, 16.0, 32.0)
STEPS = {0.25: np.linspace(25.0, 32.0, 11), 0.93: np.linspace(24.0, 31.0, 11)}


def run(spec, out):
    """Simulate one (kind, fill, T) and save its record."""
    from harness.excitation import linear_sweep
    from harness.master import FmuMaster, base_motion_input, ensure_fmu
    from harness.stepped import DwellRule, stepped_sine

    kind, fill, duration = spec
    extra = {}
    if kind == "sweep":
        ex = linear_sweep(F_START, F_END, duration, H, AMPLITUDE, t_ramp=0.02, t_tail=1.0)
    else:
        n = STEPS[fill].size
        ss = stepped_sine(STEPS[fill], H, AMPLITUDE, DwellRule(np.full(n, 30), np.full(n, 10), 0.05, 3))
        ex, extra = ss.excitation, {"step_frequency": ss.step_frequency, "slices": ss.measure_slices}
    master = FmuMaster(ensure_fmu(None))
    t0 = time.perf_counter()
    rec = master.run(base_motion_input("z", ex), [f"payload_{a}" for a in AXES], H,
                     {**PARAMETERS, "fill_fraction": fill}, stop_time=float(ex.time[-1]))
    n = min(ex.time.size, rec.time.size)
    np.savez(Path(out) / f"{kind}_fill{fill}_T{duration:g}.npz", t=ex.time[:n], x=ex.displacement[:n],
             y=np.vstack([rec.outputs[f"payload_{a}"][:n] for a in AXES]),
             wall=time.perf_counter() - t0, **extra)
    return spec


def _peak(f, h, lo=20.0, hi=40.0):
    band = (f > lo) & (f < hi)
    k = np.abs(h[band]).argmax()
    return float(np.abs(h[band][k])), float(f[band][k])


def tracking_peak(t, x, y, duration, cycles=6):
    """Peak of |Y/X| from least-squares fits locked to the sweep's phase, windows of `cycles` cycles."""
    phase = 2 * np.pi * (F_START * t + 0.5 * (F_END - F_START) * t ** 2 / duration)
    best = (0.0, 0.0)
    for tc in np.arange(0.3, duration - 0.3, 0.01):
        fc = F_START + (F_END - F_START) * tc / duration
        if not 20.0 < fc < 40.0:
            continue
        w = np.abs(t - tc) < 0.5 * cycles / fc
        a = np.column_stack([np.cos(phase[w]), np.sin(phase[w]), np.ones(w.sum())])
        cx = np.linalg.lstsq(a, x[w], rcond=None)[0]
        cy = np.linalg.lstsq(a, y[w], rcond=None)[0]
        ratio = np.hypot(*cy[:2]) / np.hypot(*cx[:2])
        best = max(best, (ratio, fc))
    return best


def report(out):
    from harness.frf import WelchSettings, estimate_frf, stepped_sine_frf

    print("| fill | excitation | tfestimate H1 | full-record H1 | tracking fit | stepped (steady state) | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for fill in (0.25, 0.93):
        for path in sorted(Path(out).glob(f"*_fill{fill}_T*.npz"), key=lambda p: float(p.stem.split("_T")[1])):
            d = np.load(path)
            t, x, y = d["t"], d["x"], d["y"][AXES.index("z")]
            dt = t[1] - t[0]
            if "step_frequency" in d:
                r = stepped_sine_frf(t, x, y, d["step_frequency"], d["slices"])
                k = np.abs(r.H).argmax()
                print(f"| {fill:.0%} | stepped, {len(r.frequency)} steps | | | | "
                      f"{abs(r.H[k]):.2f} @ {r.frequency[k]:.1f} Hz | {float(d['wall']):.0f} |")
                continue
            duration = float(path.stem.split("_T")[1])
            welch = estimate_frf(x, y, dt, WelchSettings())
            full = estimate_frf(x, y, dt, WelchSettings(window="boxcar", n_segments=1,
                                                        nfft=1 << int(np.ceil(np.log2(4 * t.size)))))
            pw, pf, pt = _peak(welch.frequency, welch.H), _peak(full.frequency, full.H), \
                tracking_peak(t, x, y, duration)
            print(f"| {fill:.0%} | sweep in {duration:g} s | {pw[0]:.2f} @ {pw[1]:.1f} Hz | "
                  f"{pf[0]:.2f} @ {pf[1]:.1f} Hz | {pt[0]:.2f} @ {pt[1]:.1f} Hz | | {float(d['wall']):.0f} |")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="study-records")
    p.add_argument("--report", action="store_true", help="only report the records in --out")
    a = p.parse_args(argv)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    if not a.report:
        specs = sorted([("sweep", f, T) for f in (0.25, 0.93) for T in DURATIONS]
                       + [("step", f, 0.0) for f in (0.25, 0.93)],
                       key=lambda s: -(0.1 + s[1]) * (s[2] or 10.0))
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
            for spec in pool.map(run, specs, [a.out] * len(specs)):
                print("done", spec, flush=True)
    report(a.out)


if __name__ == "__main__":
    main()

"""A case's simulated steps under the paper preset's dwell rule, on its still bed's linear model.

    python studies/band_dwell_linear.py --input rx --fill 0.93
    python studies/band_dwell_linear.py --input rx --fill 0.93 --damp 4=0.012 --damp 5=0.012

The case's steps that the sweep simulates (those its locked or rolling bed does not answer,
:meth:`harness.presets.SweepSettings.locked`) run in the same order, with the same start ramp,
glides, windows, tolerance and longest dwell as through the FMU
(:meth:`~harness.presets.SweepSettings.case_dwell_rule`), but on the still bed's reduced model
(:meth:`~harness.presets.SweepSettings.locked_model`: no particles, the structure's damping)
driven by the base displacement of the input axis; the judged outputs are the input's three
payload axes, as in a case. ``--damp MODE=ZETA`` sets a mode's damping ratio (index among the
model's modes, 0-5 the suspension's), to mimic the damping the particles add. Prints per step
the exact |H|, the estimate's error against it, the dwell and whether it settled. Recorded in
docs/studies/speed-levers.md (thirtieth session) beside the whole simulated cases.
"""

import argparse
import dataclasses

import numpy as np
from scipy import signal

from harness.frf import stepped_sine_frf
from harness.presets import PAPER, PAPER_OUTPUTS
from harness.stepped import measure_stepped
from harness.sweep import Case
from mgsp_core.interface import AXES
from mgsp_core.structure.modal import modal_transmissibility

#: sample interval [s]: the presets' longest communication step, which the band's steps use
H = 1e-4


def modal_advance(rm, axis: str, rows: list, h: float):
    """``advance(u, h) -> y`` of the reduced model `rm` driven on base axis `axis`, outputs the
    payload rows `rows` at the input's samples (a lag of one sample against the FMU's, which
    moves only the phase): each mode ``q'' + 2 zeta w q' + w^2 q = -L
    a_b`` (relative coordinates) as a bilinear filter at `h` [s], ``y = R x_b + Phi q``."""
    k = AXES.index(axis)
    filters = []
    c = 2.0 / h  # the bilinear transform s = c (z - 1) / (z + 1), written out
    for w, z, l in zip(rm.omega_rad_s, rm.damping_ratio, rm.participation[:, k]):
        a = np.array([c * c + 2.0 * z * w * c + w * w, 2.0 * (w * w - c * c), c * c - 2.0 * z * w * c + w * w])
        filters.append((-l * np.array([1.0, 2.0, 1.0]), a, np.zeros(2)))
    phi, rigid = rm.phi_top[rows], rm.rigid_top[rows, k]

    def advance(u, _h):
        q = np.empty((len(filters), u.shape[1]))
        for i, (b, a, zi) in enumerate(filters):
            q[i], zi[:] = signal.lfilter(b, a, u[2], zi=zi)
        return rigid[:, None] * u[0] + phi @ q

    return advance


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", default="rx", choices=AXES)
    ap.add_argument("--fill", type=float, default=0.93)
    ap.add_argument("--damp", action="append", default=[], metavar="MODE=ZETA")
    a = ap.parse_args()
    s = PAPER.validated()
    params = Case(a.input, a.fill).parameters(s)
    f_all = np.asarray(s.frequencies_hz)
    amplitude = s.amplitude(a.input)
    locked = s.locked(params, a.input, f_all, amplitude, "displacement")
    rm = s.locked_model(params, a.input)
    zeta = rm.damping_ratio.copy()
    for text in a.damp:
        mode, value = text.split("=")
        zeta[int(mode)] = float(value)
    rm = dataclasses.replace(rm, damping_ratio=zeta)
    rows = [AXES.index(o) for o in PAPER_OUTPUTS[a.input]]
    sim = dataclasses.replace(s, frequencies_hz=tuple(f_all[~locked]))
    rule = sim.case_dwell_rule(params, a.input, amplitude, "displacement")
    rec = measure_stepped(modal_advance(rm, a.input, rows, H), np.zeros(len(rows)), sim.run_order(),
                          lambda f: H, amplitude, rule, range(len(rows)))
    est = stepped_sine_frf(rec.excitation.time, rec.excitation.displacement, rec.outputs,
                           rec.step_frequency, rec.measure_slices, rec.lines_hz)
    measured = est.H[0]
    exact = modal_transmissibility(rm, rec.step_frequency)[rows[0], AXES.index(a.input)]
    print(f"{a.input} at {100 * a.fill:g} % fill, suspension modes {np.round(rm.frequencies_hz[:6], 3)} Hz, "
          f"damping {np.round(zeta[:6], 5)}: {rec.excitation.time[-1]:.2f} s simulated")
    print("| step [Hz] | exact |H| | estimate / exact - 1 | dwell [s] | settled |")
    print("|---|---|---|---|---|")
    for f, e, m, dwell, ok in zip(rec.step_frequency, exact, measured, rec.dwell_s, rec.settled):
        print(f"| {f:g} | {abs(e):.4g} | {abs(m) / abs(e) - 1:+.4f} | {dwell:.2f} | {'yes' if ok else 'no'} |")
    print(f"dwell over the simulated steps: {rec.dwell_s.sum():.2f} s")


if __name__ == "__main__":
    main()

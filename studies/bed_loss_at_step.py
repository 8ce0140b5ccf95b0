"""A bed's effective loss factor at one step of a case, beside what its still bed's model gives.

    python studies/bed_loss_at_step.py --input rx --fill 0.93 --frequency 30.5
    python studies/bed_loss_at_step.py --input rz --fill 0.5 --frequency 31 --seconds 3

The case's coupled simulator (the paper preset's cells and communication step for that input
and fill) driven on its input axis at one frequency from rest (a 0.2 s start taper, the
preset's amplitude) for `--seconds`. Over the last second, the particles' dissipated power P
[W]; over the last half second, the top body's motion u (the payload CM's six displacement
amplitudes [m, rad], fundamentals at the step frequency). The effective loss factor is P over
what the still bed's carried mass M (``harness.presets`` ``_still_bed``: the mass that answers
the case's locked steps) would dissipate given a loss factor of 1 at that motion,
``0.5 w^3 Re(u^H M u)``. Printed beside the measured and the still bed's |H| and the structure's
modal dissipation [W]. Recorded in docs/studies/speed-levers.md (thirtieth session).
"""

import argparse
import math
import time

import numpy as np

from harness.case_design import fmu_design, moves_alike
from harness.excitation import ContinuousSine
from harness.frf import fundamental
from harness.presets import PAPER, _still_bed
from harness.sweep import Case
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.interface import AXES
from mgsp_core.structure.modal import modal_transmissibility


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", default="rx", choices=AXES)
    ap.add_argument("--fill", type=float, default=0.93)
    ap.add_argument("--frequency", type=float, default=30.5, help="[Hz]")
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time from rest [s]")
    a = ap.parse_args()
    s = PAPER.validated()
    p = s.case_parameters(Case(a.input, a.fill).parameters(s), a.input)
    h = s.communication_step(p, a.frequency)
    amplitude = s.amplitude(a.input)
    rm, _, _, _, carried = _still_bed(p, moves_alike(p, a.input))
    k = AXES.index(a.input)
    t0 = time.perf_counter()
    sim = CoupledSimulator(fmu_design(p))
    n = int(round(a.seconds / h))
    base_motion = ContinuousSine(a.frequency, h, amplitude, ramp_s=0.2).dwell(n * h)
    base = np.zeros((3, 6))
    payload, particle, structure = np.empty((n, 6)), np.empty(n), np.empty(n)
    for i in range(n):
        base[:, k] = base_motion.displacement[i], base_motion.velocity[i], base_motion.acceleration[i]
        payload[i] = np.asarray(sim.step(h, base), dtype=float).ravel()[:6]
        particle[i], structure[i] = sim.particle_dissipation(), sim.structural_dissipation()
    t = base_motion.time[:n] + h  # the outputs are one step after the input
    last = t >= t[-1] - 1.0
    power, structure_power = np.polyfit(t[last], particle[last], 1)[0], np.polyfit(t[last], structure[last], 1)[0]
    half = t >= t[-1] - 0.5
    x = fundamental(t[half], base_motion.displacement[:n][half], a.frequency)[0]
    u = np.array([fundamental(t[half], payload[half, j], a.frequency)[0] for j in range(6)])
    w = 2.0 * math.pi * a.frequency
    reference = 0.5 * w ** 3 * float(np.real(np.conj(u) @ carried @ u))
    still = abs(modal_transmissibility(rm, np.array([a.frequency]))[k, k, 0])
    print(f"{a.input} at {100 * a.fill:g} % fill, {a.frequency:g} Hz: |H| {abs(u[k] / x):.4g} (still bed "
          f"{still:.4g}), particles {1e3 * power:.4g} mW, structure {1e3 * structure_power:.4g} mW, "
          f"effective loss factor {power / reference:.4f} ({time.perf_counter() - t0:.0f} s wall)")


if __name__ == "__main__":
    main()

"""The locked-bed regime: the settled particles as rigid added mass, linear model, every cell.

    python studies/locked_bed.py

Prints, per fill fraction, the bed's mass and CM height, the six suspension frequencies and
the peaks of X/X, Z/Z, thetaX/thetaX and thetaZ/thetaZ (scipy find_peaks, 1 dB prominence,
5 mHz grid). Recorded in docs/studies/locked-bed.md.
"""

import dataclasses

import numpy as np
from scipy.signal import find_peaks

from mgsp_core.config import default_design
from mgsp_core.particles.bed import bed_from_design, locked_bed_design
from mgsp_core.structure.modal import modal_transmissibility, reduced_model

F = np.arange(20.0, 40.0, 0.005)


def main() -> None:
    base = default_design()
    for fill in (0.25, 0.5, 0.75, 0.93):
        design = dataclasses.replace(base, particles=dataclasses.replace(
            base.particles, fill_fraction=fill, representative_cells=0))
        bed = bed_from_design(design).rigid_body()
        rm = reduced_model(locked_bed_design(design))
        h = np.abs(modal_transmissibility(rm, F))
        peaks = {}
        for i, name in ((0, "X/X"), (2, "Z/Z"), (3, "thetaX/thetaX"), (5, "thetaZ/thetaZ")):
            k, _ = find_peaks(20 * np.log10(h[i, i]), prominence=1.0)
            peaks[name] = ", ".join(f"{h[i, i, j]:.0f} @ {F[j]:.2f} Hz" for j in k)
        print(f"fill {fill:g}: bed {bed.mass_kg:.3f} kg, CM z {bed.cm_m[2]:.4f} m, modes "
              f"{np.round(rm.frequencies_hz[:6], 2).tolist()} Hz; " + "; ".join(f"{k}: {v}" for k, v in peaks.items()))


if __name__ == "__main__":
    main()

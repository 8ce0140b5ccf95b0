"""The paper's boundary condition for its thetaX input, the base's Z left free, against Z held.

    python studies/free_base_z.py

Linear model, zero fill: the nominal design and 20 random builds (1 % leg stiffness,
0.1 mm joints, 1 mm CM, as docs/studies/cross-axis-tolerances.md); per build the peaks of
thetaX/thetaX, thetaY/thetaX and thetaZ/thetaX with Z held and free (28-33 Hz, 2 mHz).
Recorded in docs/studies/cross-axis-tolerances.md.
"""

import dataclasses

import numpy as np

from mgsp_core.config import Deviations, default_design
from mgsp_core.structure.linear import free_base_transmissibility, transmissibility
from mgsp_core.structure.modal import reduced_model

F = np.arange(28.0, 33.0, 0.002)


def peaks(design):
    rm = reduced_model(design)
    held = np.abs(transmissibility(rm, F)[3:, 3]).max(axis=1)
    free = np.abs(free_base_transmissibility(rm, F, (2,))[3:, 3]).max(axis=1)
    return held, free


def main() -> None:
    base = default_design()
    held, free = peaks(base)
    print("nominal: held", np.round(held, 1).tolist(), "free", np.round(free, 1).tolist())
    rows = []
    for seed in range(1, 21):
        dev = Deviations(seed=seed, leg_stiffness_std=0.01, joint_position_std_m=1e-4, cm_offset_std_m=1e-3)
        rows.append(np.concatenate(peaks(dataclasses.replace(base, deviations=dev))))
    rows = np.array(rows)
    for k, name in enumerate(("thetaX/thetaX", "thetaY/thetaX", "thetaZ/thetaX")):
        for j, bc in ((k, "held"), (k + 3, "free")):
            print(f"{name} Z {bc}: median {np.median(rows[:, j]):.0f}, 90 % {np.quantile(rows[:, j], 0.9):.0f}, "
                  f"largest {rows[:, j].max():.0f}")


if __name__ == "__main__":
    main()

"""How much of a particle bed's mass a sideways wall motion carries, against fill and level.

    python studies/sideways_mass.py --fills 0.25,0.5,0.75,0.93 --levels 0.005,0.02,0.1,0.3 --frequency 20

A patch of the default design's cells (`patch_bed`: the design's particles, sleeping as in
the FMU) shaken along x from the settled bed at rest
(`mgsp_core.particles.cell_experiment.sideways_mass`): the effective mass over the bed's
(1: rigid; 2/7: free spheres rolling without slip) and the loss factor, per fill and wall
acceleration amplitude [g]. Recorded in docs/studies/speed-levers.md (twenty-first session).
"""

import argparse

from mgsp_core.config import default_design
from mgsp_core.particles.bed import patch_bed
from mgsp_core.particles.cell_experiment import sideways_mass


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fills", default="0.25,0.5,0.75,0.93")
    ap.add_argument("--levels", default="0.005,0.02,0.1,0.3", help="wall acceleration amplitudes [g]")
    ap.add_argument("--frequency", type=float, default=20.0, help="[Hz]")
    ap.add_argument("--cells", type=int, default=7)
    ap.add_argument("--cycles", type=float, default=8.0)
    a = ap.parse_args()
    design = default_design()
    g = design.structure.gravity_m_s2
    for fill in map(float, a.fills.split(",")):
        for level in map(float, a.levels.split(",")):
            bed = patch_bed(design, a.cells, fill=fill)
            bed.prime()
            m, eta = sideways_mass(bed, level * g, a.frequency, a.cycles)
            print(f"fill {fill:.2f} level {level:g} g at {a.frequency:g} Hz: m_eff / m_bed {m:.3f}, "
                  f"loss factor {eta:.3f}; {int(bed.arrays.sleep.sum())} of {bed.arrays.sleep.size} cells "
                  f"asleep at the end", flush=True)


if __name__ == "__main__":
    main()

"""DEM throughput benchmark: a shaken honeycomb patch, ours against LIGGGHTS 3.8.

    python benchmarks/dem_throughput.py [--steps 20000] [--repeats 5] [--cells 64] [--per-cell 60]
                                        [--amplitude 1e-3] [--no-liggghts]
    python benchmarks/dem_throughput.py --beds [--steps 100000] [--repeats 3]

Scenario (both codes identical): 64 hexagonal cells of the default honeycomb (9.525 mm
across flats, 0.0508 mm foil, 10 mm core), 60 steel spheres of 2 mm in each (3840; the beds
of the FMU's defaults are 14 cells of 77 at 93 % fill, of 15-20 at 25 %; the anchor runs use
19 cells of 77, the defaults until 2026-12-24: ``--cells 19 --per-cell 77``),
E = 2e9 Pa, nu = 0.3, e = 0.6, mu = 0.3 (particle and wall), no rolling resistance,
gravity -z, walls shaken in z at 1 mm / 30 Hz (3.6 g: the beds fly, with well under one
contact per particle; ``--amplitude 2e-4``, 0.7 g, keeps them dense and awake, about two
per particle as the FMU's beds in motion have), dt = 1e-6 s, 20,000 steps, starting from
the same settled beds at rest.  LIGGGHTS gets the restitution that gives the same damping
coefficient as ours (its ``limitForce on`` clips the normal force at zero as we do) and one
mesh of 64 separate cells 1 mm apart.  Reported: particle-steps per second (ours: median
and spread over repeats, compilation excluded; LIGGGHTS: its loop time), the dissipated
power over the second half of both, the contacts per particle at the end of ours, and our
throughput at 16, 32 and 64 cells.
Nothing LIGGGHTS writes is kept (a temporary directory).

``--beds`` runs, instead, the beds a paper-preset case steps (:data:`BEDS`: 14 cells of 15 spheres,
the 25 % fill's monolayer, and of 77, the 93 % fill's dense bed, each shaken at 0.2 mm (0.7 g)
and 1 mm (3.6 g)), each against LIGGGHTS in the same run, and prints one table row per bed
(ours on the process's threads and on one), over 100,000 steps (0.1 s) unless ``--steps`` says
otherwise: over 20,000 a flying bed's dissipation in the second half depends on when its few
impacts fall (14 x 15 at 3.6 g: ours 3.0e-8 W, LIGGGHTS 9.7e-7 W; over 200,000 steps 0.0710 W
both). The powers compare the two codes where the beds lift off (3.6 g); at 0.7 g they settle
into sticking contact and their dissipation decays towards zero, so there the ratio compares two
decaying transients (docs/studies/speed-levers.md, twenty-sixth session).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mgsp_core.config import default_design  # noqa: E402
from mgsp_core.coupled.kernels import contact_count  # noqa: E402
from mgsp_core.particles import kernels as dk  # noqa: E402
from mgsp_core.particles.bed import damping_beta, patch_bed  # noqa: E402
from mgsp_core.particles.cell_experiment import shake  # noqa: E402

FREQ = 30.0


def scenario_design():
    d = default_design()
    p = dataclasses.replace(d.particles, diameter_m=0.002, density_kg_m3=7800.0,
                            youngs_modulus_pa=2e9, poisson_ratio=0.3, restitution=0.6,
                            wall_restitution=0.6, friction=0.3, wall_friction=0.3,
                            rolling_friction=0.0, time_step_s=1e-6)
    return dataclasses.replace(d, particles=p)


def one_thread_rates(design, cells, per_cell, steps, repeats, amp):
    """Our particle-steps per second (:func:`run_ours`) with numba on one thread."""
    import numba

    nthreads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return run_ours(design, cells, per_cell, steps, repeats, amp)[1]
    finally:
        numba.set_num_threads(nthreads)


def machine_load() -> str:
    """The one-minute load average and the core count, as printed beside each timing."""
    return f"machine load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


def run_ours(design, cells, per_cell, steps, repeats, amp):
    bed = patch_bed(design, cells, fill=0.5, per_cell=per_cell)
    bed.prime()
    state = bed.get_state()
    shake(bed, 2, amp, FREQ, 10)  # compile / load the cache
    rates, powers = [], []
    half = steps // 2
    for _ in range(repeats):
        bed.set_state(state)
        acc, _, _, w1 = shake(bed, 2, amp, FREQ, half)
        d_half = acc[1:].sum()
        acc, _, _, w2 = shake(bed, 2, amp, FREQ, steps - half, t0_s=half * bed.dt, acc=acc)
        rates.append(bed.n_particles * steps / (w1 + w2))
        powers.append((acc[1:].sum() - d_half) / ((steps - half) * bed.dt))
    contacts = contact_count(bed.arrays, bed.prm) / bed.n_particles  # at the end (every repeat alike)
    bed.set_state(state)
    return bed, np.array(rates), np.array(powers), contacts


def _stl(bed, spacing):
    """ASCII STL of all cells (inner faces), cell c centred at spacing-grid position c."""
    apo = bed.prm[dk.P_APO]
    hh = bed.prm[dk.P_HH]
    rc = apo / math.cos(math.pi / 6)
    lines = ["solid cells"]

    def tri(a, b, c):
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        lines.append(f" facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}\n  outer loop")
        for p in (a, b, c):
            lines.append(f"   vertex {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}")
        lines.append("  endloop\n endfacet")

    for c in range(bed.n_cells):
        o = spacing[c]
        ang = math.pi / 6 + np.arange(6) * math.pi / 3
        v = np.column_stack([rc * np.cos(ang), rc * np.sin(ang)])
        lo = [np.array([o[0] + x, o[1] + y, -hh]) for x, y in v]
        hi = [np.array([o[0] + x, o[1] + y, hh]) for x, y in v]
        for k in range(6):
            k1 = (k + 1) % 6
            tri(lo[k], lo[k1], hi[k1])
            tri(lo[k], hi[k1], hi[k])
        cb = np.array([o[0], o[1], -hh])
        ct = np.array([o[0], o[1], hh])
        for k in range(6):
            k1 = (k + 1) % 6
            tri(cb, lo[k1], lo[k])
            tri(ct, hi[k], hi[k1])
    lines.append("endsolid cells")
    return "\n".join(lines) + "\n"


LIGGGHTS_INPUT = """\
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
hard_particles yes
read_data bed.data
neighbor {skin} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {E}
fix m2 all property/global poissonsRatio peratomtype {nu}
fix m3 all property/global coefficientRestitution peratomtypepair 1 {e}
fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}
pair_style gran model hertz tangential history {limit}
pair_coeff * *
timestep {dt}
fix gravi all gravity {g} vector 0.0 0.0 -1.0
fix cad all mesh/surface/stress file cells.stl type 1
fix walls all wall/gran model hertz tangential history mesh n_meshes 1 meshes cad {limit}
fix integr all nve/sphere
fix shake all move/mesh mesh cad wiggle amplitude 0.0 0.0 {amp} period {period}
compute rke all erotate/sphere
variable pe atom mass*{g}*z
compute pes all reduce sum v_pe
variable vz equal {amp}*2*PI/{period}*cos(2*PI*step*dt/{period})
variable pin equal -f_cad[3]*v_vz
fix pavg all ave/time 1 {half} {half} v_pin file pin.txt
variable etot equal ke+c_rke+c_pes
thermo_style custom step atoms ke c_rke c_pes v_etot
thermo {half}
thermo_modify lost error norm no
run {steps}
"""


def run_liggghts(bed, design, steps, exe, amp):
    p = design.particles
    tmp = Path(tempfile.mkdtemp(prefix="mgsp_liggghts_"))
    try:
        n = bed.particles_per_cell
        # a grid with 1 mm between the hexagons' flats (x) and between their corners (y)
        apo = bed.prm[dk.P_APO]
        px = 2.0 * apo + 1e-3
        py = 2.0 * apo / math.cos(math.pi / 6) + 1e-3
        side = int(math.ceil(math.sqrt(bed.n_cells)))
        spacing = np.array([[px * (c % side), py * (c // side)] for c in range(bed.n_cells)])
        (tmp / "cells.stl").write_text(_stl(bed, spacing))
        x = bed.arrays.x.copy()
        for c in range(bed.n_cells):
            x[c * n:(c + 1) * n, 0:2] += spacing[c]
        lo = x.min(0) - 0.01
        hi = x.max(0) + 0.01
        rows = [f"{i + 1} 1 {p.diameter_m:.9e} {p.density_kg_m3:.9e} {x[i, 0]:.12e} "
                f"{x[i, 1]:.12e} {x[i, 2]:.12e}" for i in range(len(x))]
        (tmp / "bed.data").write_text(
            f"LIGGGHTS data file\n\n{len(x)} atoms\n1 atom types\n\n"
            f"{lo[0]:.9e} {hi[0]:.9e} xlo xhi\n{lo[1]:.9e} {hi[1]:.9e} ylo yhi\n"
            f"{lo[2]:.9e} {hi[2]:.9e} zlo zhi\n\nAtoms\n\n" + "\n".join(rows) + "\n")
        beta = damping_beta(p.restitution)
        e_in = math.exp(beta * math.pi / math.sqrt(1 - beta * beta))
        half = steps // 2
        kw = dict(skin=0.1 * p.diameter_m, E=p.youngs_modulus_pa, nu=p.poisson_ratio, e=f"{e_in:.10f}",
                  mu=p.friction, dt=bed.dt, g=design.structure.gravity_m_s2, amp=amp,
                  period=f"{1 / FREQ:.12g}", half=half, steps=steps)
        for limit in ("limitForce on", ""):
            (tmp / "in.bench").write_text(LIGGGHTS_INPUT.format(limit=limit, **kw))
            t0 = time.perf_counter()
            proc = subprocess.run([exe, "-in", "in.bench", "-log", "log.txt"], cwd=tmp,
                                  capture_output=True, text=True, errors="replace")
            wall = time.perf_counter() - t0
            if proc.returncode == 0:
                break
            print(f"LIGGGHTS failed with '{limit}':", (proc.stdout + proc.stderr)[-600:])
        if proc.returncode != 0:
            return None
        log = (tmp / "log.txt").read_text()
        m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", log)
        loop = float(m.group(1)) if m else wall
        pin = np.loadtxt(tmp / "pin.txt", comments="#")
        pin = np.atleast_2d(pin)
        e_rows = re.findall(r"^\s*(\d+)\s+\d+\s+\S+\s+\S+\s+\S+\s+(\S+)\s*$", log, re.M)
        e = {int(s): float(v) for s, v in e_rows}
        t_half = (steps - half) * bed.dt
        p_diss = pin[-1, 1] - (e[steps] - e[half]) / t_half
        return dict(rate=len(x) * steps / loop, loop_s=loop, power=p_diss, limit=limit,
                    restitution_input=e_in, input_power=pin[-1, 1])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


#: (cells, spheres per cell, amplitude [m] at 30 Hz) of ``--beds``
BEDS = ((14, 15, 2e-4), (14, 15, 1e-3), (14, 77, 2e-4), (14, 77, 1e-3))


def beds_table(design, steps, repeats, exe) -> int:
    """The ``--beds`` table: ours (threads, one thread) and LIGGGHTS on each of :data:`BEDS`."""
    import numba

    g = design.structure.gravity_m_s2
    print("| bed | g | contacts/particle | ours [particle-steps/s] | ours, 1 thread | LIGGGHTS | ratio | "
          "ratio, 1 thread | power ours/LIGGGHTS |\n|---|---|---|---|---|---|---|---|---|")
    for cells, per_cell, amp in BEDS:
        bed, rates, powers, contacts = run_ours(design, cells, per_cell, steps, repeats, amp)
        r1 = one_thread_rates(design, cells, per_cell, steps, repeats, amp)
        lg = run_liggghts(bed, design, steps, exe, amp)
        if lg is None:
            print("LIGGGHTS: failed")
            return 1
        ours, one = float(np.median(rates)), float(np.median(r1))
        print(f"| {cells} x {per_cell} | {amp * (2 * math.pi * FREQ) ** 2 / g:.2f} | {contacts:.2f} | "
              f"{ours:.3g} ({rates.min():.3g}-{rates.max():.3g}) | {one:.3g} ({r1.min():.3g}-{r1.max():.3g}) | "
              f"{lg['rate']:.3g} | {ours / lg['rate']:.2f} | {one / lg['rate']:.2f} | "
              f"{float(np.median(powers)) / lg['power']:.3f} |")
    print(f"{steps} steps of {bed.dt:g} s, {repeats} repeats; {numba.get_num_threads()} threads; {machine_load()}")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=None, help="DEM steps (default 20000; with --beds 100000)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cells", type=int, default=64, help="number of cells")
    ap.add_argument("--per-cell", type=int, default=60, help="spheres per cell")
    ap.add_argument("--amplitude", type=float, default=1e-3, help="shaking amplitude [m] (at 30 Hz)")
    ap.add_argument("--no-liggghts", action="store_true")
    ap.add_argument("--beds", action="store_true", help="the beds of a paper-preset case against LIGGGHTS")
    a = ap.parse_args(argv)
    design = scenario_design()
    a.steps = a.steps or (100000 if a.beds else 20000)
    if a.beds:
        if a.no_liggghts:
            ap.error("--beds runs LIGGGHTS beside ours: leave out --no-liggghts")
        exe = shutil.which("liggghts")
        if exe is None:
            print("--beds needs liggghts on PATH (the Debian package liggghts)")
            return 1
        return beds_table(design, a.steps, a.repeats, exe)
    bed, rates, powers, contacts = run_ours(design, a.cells, a.per_cell, a.steps, a.repeats, a.amplitude)
    print(f"ours: {bed.n_particles} particles in {bed.n_cells} cells, shaken at {a.amplitude:g} m / {FREQ:g} Hz "
          f"({a.amplitude * (2 * math.pi * FREQ) ** 2 / design.structure.gravity_m_s2:.2f} g), dt = {bed.dt:g} s, "
          f"{a.steps} steps, {a.repeats} repeats; {contacts:.2f} contacts per particle at the end")
    print(f"  throughput median {np.median(rates):.4g} particle-steps/s "
          f"(min {rates.min():.4g}, max {rates.max():.4g})")
    print(f"  dissipated power, second half: {np.median(powers):.6g} W "
          f"(repeats identical: {np.ptp(powers) == 0.0})")
    r1 = one_thread_rates(design, a.cells, a.per_cell, a.steps, 3, a.amplitude)
    print(f"  one thread: median {np.median(r1):.4g} particle-steps/s "
          f"(min {r1.min():.4g}, max {r1.max():.4g}); {machine_load()}")
    print("  scaling (5000 steps):")
    for cells in (16, 32, 64):
        b, r, _, _ = run_ours(design, cells, a.per_cell, 5000, 3, a.amplitude)
        print(f"    {cells:3d} cells, {b.n_particles:5d} particles: {np.median(r):.4g} particle-steps/s, "
              f"{b.n_particles * 5000 / np.median(r):.3f} s")
    exe = shutil.which("liggghts")
    if a.no_liggghts or exe is None:
        print("LIGGGHTS: not run" + ("" if a.no_liggghts else " (liggghts not on PATH)"))
        return 0
    lg = run_liggghts(bed, design, a.steps, exe, a.amplitude)
    if lg is None:
        print("LIGGGHTS: failed")
        return 1
    ours_p = float(np.median(powers))
    print(f"LIGGGHTS 3.8 (1 process, '{lg['limit'] or 'no limitForce'}', restitution input "
          f"{lg['restitution_input']:.4f}): loop {lg['loop_s']:.2f} s, {lg['rate']:.4g} particle-steps/s")
    print(f"  dissipated power, second half: {lg['power']:.6g} W (input power {lg['input_power']:.6g} W)")
    print(f"throughput ratio ours / LIGGGHTS: {np.median(rates) / lg['rate']:.2f}")
    print(f"dissipated power ours / LIGGGHTS: {ours_p / lg['power']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

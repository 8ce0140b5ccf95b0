"""Harmonic balance: the structure with each cell's bed as a level-dependent complex mass.

    python studies/harmonic_balance.py z93 [--steps 26,27,28] [--cells 7] [--settle 10]
        [--periods 20] [--amplitude 1e-4]
    python studies/harmonic_balance.py ratio --fill 0.93 --frequency 28.5 --levels 2,3 [...]

A bed shaken sinusoidally by its walls, ``u = A sin(2 pi f t)`` along z, moves its centre of
mass by ``X`` at the fundamental; ``r = X / U`` (complex, ``e^{i omega t}`` phasors) is its
effective mass over its mass: 1 for a bed that rides rigidly, ``Im r < 0`` where it dissipates
(the walls feed it ``-omega^3 M |U|^2 Im(r) / 2``). If each cell's bed responds to its own
wall motion at the fundamental only, the steady state of the coupled system at one base
frequency solves the reduced model with the added complex mass ``omega^2 sum_c T_c^T m_c
diag(1, 1, r_c) T_c`` on the top body (``T_c`` the cell point's map), ``r_c`` taken at the
cell's own vertical wall acceleration: a fixed point in that acceleration, found here by the
secant method on its logarithm, each evaluation of ``r`` one shaken patch (sleeping off: the
full DEM). Only the Z input, whose cells move alike and vertically (``kinematics``), is
handled; horizontal beds are held rigid. ``z93`` prints, per step, the fixed point, Z/Z, the
evaluations and their particle-steps and wall time; ``ratio`` prints r at given levels beside
the energy ledger's dissipated power (the check on the estimator). Recorded in
docs/studies/harmonic-balance.md. Nothing here is a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from mgsp_core.config import default_design
from mgsp_core.particles import honeycomb
from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import bed_from_design, locked_bed_design, patch_bed
from mgsp_core.particles.cell_experiment import shake
from mgsp_core.structure.linear import transmissibility
from mgsp_core.structure.modal import reduced_model

G = 9.80665


def bed_ratio(design, fill, f_hz, accel_m_s2, cells=7, settle=10, periods=20, per_period=64):
    """r = X_cm / U of a shaken patch of `cells` cells (vertical walls' amplitude
    accel / omega^2 [m], frequency f_hz [Hz]) over `periods` periods after `settle`; also the
    ledger's mean dissipated power [W] over them, the power r implies [W], particle-steps and
    wall time [s]."""
    omega = 2 * math.pi * f_hz
    amp = accel_m_s2 / omega**2
    d = dataclasses.replace(design, particles=dataclasses.replace(design.particles, fill_fraction=fill))
    g = d.structure.gravity_m_s2
    bed = patch_bed(d, cells, impact_speed_m_s=2 * omega * amp + math.sqrt(2 * g * d.top_platform.core_height_m))
    bed.prm[dk.P_SLEEP_V] = 0.0  # the full DEM: a sleeping cell does not update its positions
    bed.prime(np.zeros(3))
    dt = bed.dt
    per = 1.0 / f_hz
    n0, n1 = int(round(settle * per / dt)), int(round((settle + periods) * per / dt))
    chunk = max(1, int(round(per / per_period / dt)))
    acc = np.zeros(4)
    k, t, z = 0, [], []
    dis0 = None
    t0 = time.perf_counter()
    while k < n1:
        n = min(chunk, n0 - k) if k < n0 else min(chunk, n1 - k)
        acc, _, _, _ = shake(bed, 2, amp, f_hz, n, 0, t0_s=k * dt, acc=acc)
        k += n
        if k == n0:
            dis0 = acc[1:].sum()
        if k >= n0:
            t.append(k * dt)
            z.append(bed.arrays.x[:, 2].mean())
    wall = time.perf_counter() - t0
    t, z = np.array(t), np.array(z)
    keep = t - t[0] < periods * per - 0.5 * dt
    t, z = t[keep], z[keep]
    e = np.exp(-1j * omega * t)
    r = np.mean((z - z.mean()) * e) / np.mean(amp * np.sin(omega * t) * e)
    mass = bed.represented_mass_kg
    p_ledger = (acc[1:].sum() - dis0) / (n1 * dt - n0 * dt)
    p_r = -0.5 * omega**3 * mass * amp**2 * r.imag
    return r, p_ledger, p_r, n1 * bed.n_particles, wall


class Platform:
    """The reduced model and every cell's point (its bed's CM height) and bed mass at a fill."""

    def __init__(self, design, fill):
        self.design = dataclasses.replace(design, particles=dataclasses.replace(design.particles, fill_fraction=fill))
        self.fill = fill
        self.rm = reduced_model(self.design)
        layout = honeycomb.honeycomb_layout(self.design.top_platform, self.design.geometry)
        body = bed_from_design(self.design).rigid_body()
        pts = np.zeros((layout.n_cells, 3))
        pts[:, :2] = layout.centres_m
        pts += self.rm.platform_centre_m
        pts[:, 2] = body.cm_m[2]
        self.maps = self.rm.point_map(pts)  # (n_cells, 3, 6)
        self.cell_mass_kg = body.mass_kg / layout.n_cells

    def response(self, f_hz, base, r_vertical):
        """Top-body motion (6,) and every cell's vertical wall acceleration amplitude (n_cells,)
        [m/s^2] for the base displacement `base` (6,) at f_hz with the cells' vertical ratio r."""
        rm, w = self.rm, 2 * math.pi * f_hz
        mc = np.zeros((self.maps.shape[0], 3, 3), complex)
        mc[:, 0, 0] = mc[:, 1, 1] = 1.0
        mc[:, 2, 2] = r_vertical
        added = self.cell_mass_kg * np.einsum("cki,ckl,clj->ij", self.maps, mc, self.maps)
        p, rt, lp = rm.phi_top, rm.rigid_top, rm.participation
        dyn = np.diag(rm.omega_rad_s**2 - w**2 + 2j * rm.damping_ratio * rm.omega_rad_s * w)
        q = np.linalg.solve(dyn - w**2 * p.T @ added @ p, w**2 * (lp + p.T @ added @ rt) @ base)
        y = rt @ base + p @ q
        return y, w**2 * np.abs(np.einsum("cj,j->c", self.maps[:, 2, :], y))


def z_step(plat, f_hz, amplitude_m, cells, settle, periods, start_m_s2=None, tol=0.005, max_evals=8):
    """The fixed point at one Z step, the secant method started from `start_m_s2` (the last
    step's cell acceleration [m/s^2], a continuation along the steps as the stepped sine's
    path; None: the locked bed's): the evaluations, the last one the fixed point."""
    base = np.zeros(6)
    base[2] = amplitude_m

    def accel(r):
        y, a = plat.response(f_hz, base, r)
        return y, float(a.mean())

    a = accel(1.0)[1] if start_m_s2 is None else start_m_s2
    evals = []
    x_prev = f_prev = None
    x = math.log(a)
    for _ in range(max_evals):
        r, p_l, p_r, steps, wall = bed_ratio(plat.design, plat.fill, f_hz, math.exp(x), cells, settle, periods)
        y, a_out = accel(r)
        fx = math.log(a_out) - x
        evals.append(dict(accel_g=math.exp(x) / G, r=r, out_g=a_out / G, steps=steps, wall=wall,
                          p_ledger=p_l, p_r=p_r, zz=abs(y[2]) / amplitude_m))
        if abs(fx) < tol:
            break
        if f_prev is None or fx == f_prev:
            x_new = x + 0.5 * fx
        else:
            x_new = x - fx * (x - x_prev) / (fx - f_prev)
            x_new = min(max(x_new, x - 0.7), x + 0.7)
        x_prev, f_prev, x = x, fx, x_new
    return evals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("z93", "ratio"))
    ap.add_argument("--fill", type=float, default=0.93)
    ap.add_argument("--steps", default="26,27,27.5,28,28.5,29,29.5,30,31")
    ap.add_argument("--frequency", type=float, default=28.5)
    ap.add_argument("--levels", default="2,3")
    ap.add_argument("--cells", type=int, default=7)
    ap.add_argument("--settle", type=int, default=10)
    ap.add_argument("--periods", type=int, default=20)
    ap.add_argument("--amplitude", type=float, default=1e-4)
    a = ap.parse_args()
    design = default_design()
    if a.what == "ratio":
        for lv in map(float, a.levels.split(",")):
            r, p_l, p_r, steps, wall = bed_ratio(design, a.fill, a.frequency, lv * G, a.cells, a.settle, a.periods)
            print(f"fill {a.fill:g}, {a.frequency:g} Hz, {lv:g} g, {a.cells} cells, {a.settle}+{a.periods} "
                  f"periods: r = {r.real:.4f}{r.imag:+.4f}j; power from r {p_r:.4e} W, ledger {p_l:.4e} W; "
                  f"{steps:.3g} particle-steps, {wall:.1f} s", flush=True)
        return
    plat = Platform(design, a.fill)
    locked = transmissibility(reduced_model(locked_bed_design(plat.design)), np.array([float(s) for s in a.steps.split(",")]))
    start = None
    for k, f in enumerate(float(s) for s in a.steps.split(",")):
        evals = z_step(plat, f, a.amplitude, a.cells, a.settle, a.periods, start)
        last = evals[-1]
        start = last["accel_g"] * G
        print(f"{f:g} Hz: Z/Z {last['zz']:.4f} (locked {abs(locked[2, 2, k]):.3f}), cells at "
              f"{last['accel_g']:.3f} g -> {last['out_g']:.3f} g, {len(evals)} evaluations, "
              f"{sum(e['steps'] for e in evals):.3g} particle-steps, {sum(e['wall'] for e in evals):.1f} s; "
              + "; ".join(f"{e['accel_g']:.3f} g r {e['r'].real:.3f}{e['r'].imag:+.3f}j" for e in evals), flush=True)


if __name__ == "__main__":
    main()

"""The coupled simulator against the paper's method (RK45 on the coupled equations), at equal accuracy.

    python benchmarks/coupled_vs_rk45.py [--fill 0.25] [--cells 7] [--duration 0.01]
                                         [--amplitude 2e-5] [--frequency 60] [--repeats 3]

The paper integrates Eqs. 4-6 together with MATLAB's ode45. The baseline here is scipy's
``solve_ivp(method="RK45")`` on the same equations: the modal equations of the reduced model
and the particles with Hertz normal contact and restitution damping (frictionless, so that
the equations are a plain ODE without contact history), walls moving with the platform; the
right-hand side is compiled with numba so that the comparison is of methods, not of Python.
Our simulator runs the same case (friction 0) with its default DEM step and 10 us
communication steps. Both start from the same settled state; the accuracy of each is the
largest deviation of the payload's z motion (sampled every 0.1 ms) from a reference run (ours
at a quarter of the DEM step), relative to its largest value. RK45
tolerances are tightened until it is at least as accurate as ours; the wall times (median of
repeats, compilation excluded) and their ratio are printed. A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import time

import numpy as np
from numba import njit

from mgsp_core.config import default_design
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.particles import kernels as dk

AMP_M = 2e-5  # base z amplitude [m] (set by --amplitude)
FREQ_HZ = 60.0  # base z frequency [Hz] (set by --frequency)


@njit(cache=True)
def rhs(t, y, n, npart, cell_start, geom, prm, p_ref, om2, c, phi, rig, part, amp, w, planes, out):
    """d/dt of y = [q (n), q' (n), x (npart, 3), v (npart, 3)]; base z = amp sin(w t)."""
    cell_pos, weights = geom.cell_pos, geom.weights
    q = y[:n]
    qd = y[n:2 * n]
    x = y[2 * n:2 * n + 3 * npart].reshape(npart, 3)
    v = y[2 * n + 3 * npart:].reshape(npart, 3)
    xb = np.zeros(6)
    vb = np.zeros(6)
    ab = np.zeros(6)
    xb[2] = amp * math.sin(w * t)
    vb[2] = amp * w * math.cos(w * t)
    ab[2] = -amp * w * w * math.sin(w * t)
    u = rig @ xb + phi @ q
    ud = rig @ vb + phi @ qd
    r = prm[dk.P_R]
    m = prm[dk.P_M]
    acc = np.zeros((npart, 3))
    wrench = np.zeros(6)
    for cc in range(cell_start.shape[0] - 1):
        dk._cell_planes(cc, geom, prm, p_ref, u, planes)
        f_cell = np.zeros(3)
        m_cell = np.zeros(3)
        for i in range(cell_start[cc], cell_start[cc + 1]):
            acc[i, 2] -= prm[dk.P_G]
            for j in range(i + 1, cell_start[cc + 1]):
                dx = x[i] - x[j]
                dist = math.sqrt(dx[0] ** 2 + dx[1] ** 2 + dx[2] ** 2)
                d = 2.0 * r - dist
                if d > 0.0:
                    nrm = dx / dist
                    vn = (v[i, 0] - v[j, 0]) * nrm[0] + (v[i, 1] - v[j, 1]) * nrm[1] + (v[i, 2] - v[j, 2]) * nrm[2]
                    fn = prm[dk.P_KH_PP] * d ** 1.5 - prm[dk.P_GN_PP] * d ** 0.25 * vn
                    if fn > 0.0:
                        acc[i] += fn * nrm / m
                        acc[j] -= fn * nrm / m
            for k in range(8):
                s = planes[cc, k, 0] * x[i, 0] + planes[cc, k, 1] * x[i, 1] + planes[cc, k, 2] * x[i, 2] - planes[cc, k, 3]
                d = s + r
                if d > 0.0:
                    nrm = -planes[cc, k, :3]  # towards the inside
                    pc = cell_pos[cc] + x[i] - r * nrm  # contact point, global
                    lever = pc - p_ref
                    vw = ud[:3] + np.cross(ud[3:], lever)
                    vn = (v[i, 0] - vw[0]) * nrm[0] + (v[i, 1] - vw[1]) * nrm[1] + (v[i, 2] - vw[2]) * nrm[2]
                    fn = prm[dk.P_KH_PW] * d ** 1.5 - prm[dk.P_GN_PW] * d ** 0.25 * vn
                    if fn > 0.0:
                        acc[i] += fn * nrm / m
                        f_cell -= fn * nrm
                        m_cell += np.cross(lever - u[:3], -fn * nrm)
        wrench[:3] += weights[cc] * f_cell
        wrench[3:] += weights[cc] * m_cell
    qdd = phi.T @ wrench - part @ ab - c * qd - om2 * q
    out[:n] = qd
    out[n:2 * n] = qdd
    out[2 * n:2 * n + 3 * npart] = v.ravel()
    out[2 * n + 3 * npart:] = acc.ravel()
    return out


#: communication step of our runs [s]: small enough that the base-motion extrapolation
#: error (about 0.4 (2 pi f h)^2) is negligible beside the integration errors compared here
COMM_STEP_S = 1e-5
#: output sampling [s]
SAMPLE_S = 1e-4


def ours(design, duration, dt=None):
    """Payload z sampled every SAMPLE_S, wall time [s] and the simulator, from its settled state."""
    if dt is not None:
        design = dataclasses.replace(design, particles=dataclasses.replace(design.particles, time_step_s=dt))
    sim = CoupledSimulator(design)
    inp = np.zeros((3, 6))
    w = 2 * math.pi * FREQ_HZ
    h = COMM_STEP_S
    every = int(round(SAMPLE_S / h))
    n = int(round(duration / h))
    zs = np.empty(n // every)
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        inp[0, 2], inp[1, 2], inp[2, 2] = AMP_M * math.sin(w * t), AMP_M * w * math.cos(w * t), -AMP_M * w * w * math.sin(w * t)
        sim.step(h, inp)
        if (k + 1) % every == 0:
            zs[(k + 1) // every - 1] = sim.out[2]
    return zs, time.perf_counter() - t0, sim


def _state_scale(y0, n, npart):
    """Absolute tolerance scale per state: modal states, positions 1e-3 m, velocities 1e-2 m/s."""
    q_scale = max(np.max(np.abs(y0[:n])), 1e-12)
    return np.concatenate([np.full(n, q_scale), np.full(n, q_scale * 200.0), np.full(3 * npart, 1e-3),
                           np.full(3 * npart, 1e-2)])


def rk45(sim0_state, sim, duration, rtol):
    from scipy.integrate import solve_ivp

    rm, bed = sim.rm, sim.bed
    n, npart = rm.n_modes, bed.n_particles
    y0 = np.concatenate([sim0_state["q"], sim0_state["qd"], sim0_state["bed_x"].ravel(), sim0_state["bed_v"].ravel()])
    planes = np.zeros((bed.n_cells, 8, 4))
    out = np.zeros_like(y0)
    args = (n, npart, bed.arrays.cell_start, bed.geom, bed.prm, rm.ref_m, sim._om2, sim._c,
            sim._phi, sim._rig, sim._part, AMP_M, 2 * math.pi * FREQ_HZ, planes, out)
    rhs(0.0, y0, *args)  # compile
    t_eval = (np.arange(int(round(duration / SAMPLE_S))) + 1) * SAMPLE_S
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, y: rhs(t, y, *args).copy(), (0.0, t_eval[-1]), y0, method="RK45",
                    t_eval=t_eval, rtol=rtol, atol=rtol * _state_scale(y0, n, npart))
    wall = time.perf_counter() - t0
    z = rm.rigid_top[2, 2] * AMP_M * np.sin(2 * math.pi * FREQ_HZ * sol.t) \
        + rm.phi_top[2] @ (sol.y[:n] - sim0_state["q_eq"][:, None])
    return z, wall, sol.nfev


def main(argv=None) -> int:
    global AMP_M, FREQ_HZ
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fill", type=float, default=0.25)
    p.add_argument("--cells", type=int, default=7)
    p.add_argument("--duration", type=float, default=0.01, help="simulated time [s]")
    p.add_argument("--amplitude", type=float, default=AMP_M, help="base z amplitude [m]")
    p.add_argument("--frequency", type=float, default=FREQ_HZ, help="base z frequency [Hz]")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    AMP_M, FREQ_HZ = args.amplitude, args.frequency
    d = default_design()
    d = dataclasses.replace(d, particles=dataclasses.replace(
        d.particles, fill_fraction=args.fill, representative_cells=args.cells, friction=0.0,
        wall_friction=0.0, rolling_friction=0.0))
    ours(d, 2 * SAMPLE_S)  # compile
    _, _, sim = ours(d, SAMPLE_S)
    dt = sim._dt_dem
    z_ref, _, _ = ours(d, args.duration, dt=dt / 4)
    walls, z = [], None
    for _ in range(args.repeats):
        z, wall, sim = ours(d, args.duration)
        walls.append(wall)
    scale = np.max(np.abs(z_ref))
    err_ours = float(np.max(np.abs(z - z_ref)) / scale)
    fresh = CoupledSimulator(d)
    state0 = fresh.get_state()
    result = {"amplitude_m": AMP_M, "frequency_hz": FREQ_HZ,
              "peak_base_acceleration_g": AMP_M * (2 * math.pi * FREQ_HZ) ** 2 / 9.80665,
              "particles": sim.bed.n_particles, "modes": sim.rm.n_modes, "dem_step_s": dt,
              "duration_s": args.duration, "ours": {"wall_s_median": statistics.median(walls),
                                                    "wall_s": walls, "relative_error": err_ours}}
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        z_rk, wall_rk, nfev = rk45(state0, fresh, args.duration, rtol)
        err = float(np.max(np.abs(z_rk - z_ref)) / scale)
        result.setdefault("rk45", []).append({"rtol": rtol, "wall_s": wall_rk, "nfev": int(nfev),
                                              "relative_error": err})
        print(json.dumps(result["rk45"][-1]), flush=True)
        if err <= err_ours:
            result["ratio_rk45_over_ours_at_equal_accuracy"] = wall_rk / statistics.median(walls)
            break
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Numba kernels of the coupled FEM-DEM step: modal equations and particles advanced together.

Plain ``@njit(cache=True)`` functions over SI arrays, no I/O, no allocation in the loop.
The layer :mod:`mgsp_core.coupled.simulator` builds the arrays. :func:`comm_step` and
:func:`advance`, which call the DEM once per sub-step, are compiled without numba's reference
counting (``_nrt=False``, as the DEM's step path is: see :mod:`mgsp_core.particles.kernels`).

Per sub-step of dt (tau from the communication step's start):

1. the base motion is the Taylor extrapolation of the step-start values,
   a(tau) = a0 + j tau + s tau^2/2, v = v0 + a0 tau + j tau^2/2 + s tau^3/6,
   x = x0 + v0 tau + a0 tau^2/2 + j tau^3/6 + s tau^4/24, with the jerk j and snap s of the
   quadratic through the last three step-start accelerations (:func:`base_derivatives`);
2. the modal equations q'' + 2 zeta Omega q' + Omega^2 q = Phi_top^T W - L a_b(tau) are advanced
   exactly (second-order-hold discretisation) with the particle wrench W held over the step;
3. the platform's motion at the end of the sub-step moves the cell walls, and the DEM advances
   the particles one step, giving the new wrench W.

The ledger accumulates, per run: work done by the base, structural (modal) dissipation and the
work the particle wrench does on the platform (W . delta u_top, exact for a held W).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mgsp_core.particles.kernels import cell_contacts, dem_step

# ledger indices
L_WORK_BASE = 0  # work done by the base on the structure [J]
L_DISS_STRUCT = 1  # dissipated by the modal damping [J]
L_WORK_PARTICLES = 2  # work done by the particles' wrench on the platform [J]
N_LEDGER = 3


@njit(cache=True)
def _base(x0, v0, a0, jerk, snap, tau, xb, vb, ab):
    for k in range(6):
        ab[k] = a0[k] + (jerk[k] + 0.5 * snap[k] * tau) * tau
        vb[k] = v0[k] + (a0[k] + (0.5 * jerk[k] + snap[k] * tau / 6.0) * tau) * tau
        xb[k] = x0[k] + (v0[k] + (0.5 * a0[k] + (jerk[k] / 6.0 + snap[k] * tau / 24.0) * tau) * tau) * tau


@njit(cache=True)
def base_derivatives(base, clock, jerk, snap):
    """Jerk and snap (6,) [/s^3, /s^4] of the quadratic through the step-start accelerations
    base[2], base[3], base[4] (now, one and two steps ago) at the times 0, -clock[1],
    -clock[1] - clock[2] (divided differences); one step back only: the line, snap 0; none:
    both 0. Extrapolated over a step of h, the base acceleration's error goes as (omega h)^3
    against (omega h)^2 for the line (docs/studies/step-size.md)."""
    h1, h2 = clock[1], clock[2]
    for k in range(6):
        if h1 > 0.0:
            d1 = (base[2, k] - base[3, k]) / h1
            if h2 > 0.0:
                d2 = (d1 - (base[3, k] - base[4, k]) / h2) / (h1 + h2)
                jerk[k] = d1 + d2 * h1
                snap[k] = 2.0 * d2
            else:
                jerk[k] = d1
                snap[k] = 0.0
        else:
            jerk[k] = 0.0
            snap[k] = 0.0


@njit(cache=True)
def _top_motion(phi_top, rigid_top, q, xb, out):
    """out (6,) = R_top xb + Phi_top q."""
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += rigid_top[i, k] * xb[k]
        for m in range(q.shape[0]):
            s += phi_top[i, m] * q[m]
        out[i] = s


@njit(cache=True)
def _modal_load(phi_top, part, wrench, ab, jerk, snap, tau, f0, slope):
    """f0 = Phi_top^T W - L a_b, slope = -L (j + s tau) (per mode)."""
    for m in range(f0.shape[0]):
        s = 0.0
        r = 0.0
        for i in range(6):
            s += phi_top[i, m] * wrench[i] - part[m, i] * ab[i]
            r -= part[m, i] * (jerk[i] + snap[i] * tau)
        f0[m] = s
        slope[m] = r


@njit(cache=True)
def _modal_curvature(part, snap, curv):
    """curv = -L s (per mode): the load's second derivative, the same over a communication step."""
    for m in range(curv.shape[0]):
        c = 0.0
        for i in range(6):
            c -= part[m, i] * snap[i]
        curv[m] = c


@njit(cache=True)
def _load_at(f0, slope, curv, t, out):
    """out = the load f0 + slope t + curv t^2 / 2 at t [s] into the sub-step."""
    for m in range(f0.shape[0]):
        out[m] = f0[m] + (slope[m] + 0.5 * curv[m] * t) * t


@njit(cache=True)
def _powers(part, om2, c, q, qd, f, vb):
    """(v_b . L^T q'', sum c q'^2) with q'' = f - c q' - Omega^2 q."""
    pb = 0.0
    pd = 0.0
    for m in range(q.shape[0]):
        qdd = f[m] - c[m] * qd[m] - om2[m] * q[m]
        s = 0.0
        for i in range(6):
            s += part[m, i] * vb[i]
        pb += s * qdd
        pd += c[m] * qd[m] * qd[m]
    return pb, pd


@njit(cache=True)
def _kinetic_and_reaction_work(m_rigid, rigid_top, wrench, xb, vb):
    """(1/2 v_b^T M_r v_b, (R_top^T W) . x_b)."""
    ke = 0.0
    rw = 0.0
    for i in range(6):
        s = 0.0
        r = 0.0
        for j in range(6):
            s += m_rigid[i, j] * vb[j]
            r += rigid_top[j, i] * wrench[j]
        ke += 0.5 * vb[i] * s
        rw += r * xb[i]
    return ke, rw


@njit(cache=True)
def _propagate(disc, q, qd, f0, slope, curv, q_out, qd_out):
    for m in range(q.shape[0]):
        q_out[m] = (disc[m, 0] * q[m] + disc[m, 1] * qd[m] + disc[m, 4] * f0[m] + disc[m, 6] * slope[m]
                    + disc[m, 8] * curv[m])
        qd_out[m] = (disc[m, 2] * q[m] + disc[m, 3] * qd[m] + disc[m, 5] * f0[m] + disc[m, 7] * slope[m]
                     + disc[m, 9] * curv[m])


@njit(cache=True, _nrt=False)
def advance(n_sub, dt, disc, disc_half, om2, c, phi_top, rigid_top, part, m_rigid,
            x0, v0, a0, jerk, snap, q, qd, wrench, ledger,
            bed, geom, prm, p_ref, dem_acc, scratch, work):
    """Advance the coupled system n_sub sub-steps of dt [s] from the communication step's start.

    Parameters
    ----------
    disc, disc_half : (n, 10) per-mode exact discretisation for dt and dt/2:
        [P11, P12, P21, P22, G0_1, G0_2, G1_1, G1_2, G2_1, G2_2], s(dt) = P s + G0 f0 + G1 r
        + G2 c for s = [q, q'] under the load f0 + r tau + c tau^2 / 2.
    om2, c : (n,) Omega^2 [rad^2/s^2] and 2 zeta Omega [rad/s].
    phi_top : (6, n); rigid_top : (6, 6); part : (n, 6) L; m_rigid : (6, 6) [kg, kg m, kg m^2].
    x0, v0, a0, jerk, snap : (6,) base displacement, velocity, acceleration, jerk and snap at
        the step start [m, rad; /s; /s^2; /s^3; /s^4].
    q, qd : (n,) modal state, updated in place. wrench : (6,) particle wrench at the payload CM
        [N, N m], updated. ledger : (N_LEDGER,) [J], accumulated (power integrals by Simpson's
        rule over each sub-step).
    bed, geom, prm, p_ref, dem_acc : the DEM's arrays (see
        :func:`mgsp_core.particles.kernels.dem_step`); bed None: no particles (numba then
        compiles the DEM out).
    scratch : (7, >=6) and work : (6, >=n) work arrays.
    """
    xb, vb, ab = scratch[0], scratch[1], scratch[2]
    u, ud, u_old, udd = scratch[3], scratch[4], scratch[5], scratch[6]
    n = q.shape[0]
    f0, slope, curv, qm, qdm, fm = work[0, :n], work[1, :n], work[2, :n], work[3, :n], work[4, :n], work[5, :n]
    _modal_curvature(part, snap, curv)
    for k in range(n_sub):
        tau = k * dt
        _base(x0, v0, a0, jerk, snap, tau, xb, vb, ab)
        _modal_load(phi_top, part, wrench, ab, jerk, snap, tau, f0, slope)
        pb0, pd0 = _powers(part, om2, c, q, qd, f0, vb)
        _top_motion(phi_top, rigid_top, q, xb, u_old)
        ke0, rw0 = _kinetic_and_reaction_work(m_rigid, rigid_top, wrench, xb, vb)
        # mid-step state, for Simpson's rule
        _propagate(disc_half, q, qd, f0, slope, curv, qm, qdm)
        _load_at(f0, slope, curv, 0.5 * dt, fm)
        _base(x0, v0, a0, jerk, snap, tau + 0.5 * dt, xb, vb, ab)
        pbm, pdm = _powers(part, om2, c, qm, qdm, fm, vb)
        _propagate(disc, q, qd, f0, slope, curv, qm, qdm)
        for m in range(n):
            q[m] = qm[m]
            qd[m] = qdm[m]
        _load_at(f0, slope, curv, dt, fm)
        _base(x0, v0, a0, jerk, snap, tau + dt, xb, vb, ab)
        pb1, pd1 = _powers(part, om2, c, q, qd, fm, vb)
        _top_motion(phi_top, rigid_top, q, xb, u)
        ke1, rw1 = _kinetic_and_reaction_work(m_rigid, rigid_top, wrench, xb, vb)
        wp = 0.0
        for i in range(6):
            wp += wrench[i] * (u[i] - u_old[i])
        ledger[L_WORK_BASE] += (pb0 + 4.0 * pbm + pb1) * dt / 6.0 + (ke1 - ke0) - (rw1 - rw0)
        ledger[L_DISS_STRUCT] += (pd0 + 4.0 * pdm + pd1) * dt / 6.0
        ledger[L_WORK_PARTICLES] += wp
        if bed is not None:
            for i in range(6):
                s = 0.0
                a = 0.0
                for j in range(6):
                    s += rigid_top[i, j] * vb[j]
                    a += rigid_top[i, j] * ab[j]
                for m in range(n):
                    s += phi_top[i, m] * qd[m]
                    a += phi_top[i, m] * (fm[m] - c[m] * qd[m] - om2[m] * q[m])
                ud[i] = s
                udd[i] = a
            dem_step(bed, geom, prm, p_ref, u, ud, udd, wrench, dem_acc)


@njit(cache=True)
def _structure_energy(model, q, qd, vb):
    """Kinetic (absolute) plus strain energy of the structure [J]."""
    om2, c, phi_top, rigid_top, part, m_rigid = model
    e = 0.0
    for m in range(q.shape[0]):
        s = 0.0
        for i in range(6):
            s += part[m, i] * vb[i]
        e += 0.5 * qd[m] * qd[m] + qd[m] * s + 0.5 * om2[m] * q[m] * q[m]
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += m_rigid[i, j] * vb[j]
        e += 0.5 * vb[i] * s
    return e


@njit(cache=True)
def outputs(model, base, q, qd, wrench, q_eq, wrench_eq, out):
    """out (24,): payload CM displacement from equilibrium, velocity, acceleration (6 each,
    [m, rad], /s, /s^2) and the reaction on the base about its centre (6, [N, N m])."""
    om2, c, phi_top, rigid_top, part, m_rigid = model
    n = q.shape[0]
    xb, vb, ab = base[0], base[1], base[2]
    for i in range(24):
        out[i] = 0.0
    for m in range(n):
        f = -c[m] * qd[m] - om2[m] * q[m]
        for i in range(6):
            f += phi_top[i, m] * wrench[i] - part[m, i] * ab[i]
        for i in range(6):
            out[i] += phi_top[i, m] * (q[m] - q_eq[m])
            out[6 + i] += phi_top[i, m] * qd[m]
            out[12 + i] += phi_top[i, m] * f
            out[18 + i] -= part[m, i] * f
    for i in range(6):
        for k in range(6):
            out[i] += rigid_top[i, k] * xb[k]
            out[6 + i] += rigid_top[i, k] * vb[k]
            out[12 + i] += rigid_top[i, k] * ab[k]
            out[18 + i] += -m_rigid[i, k] * ab[k] + rigid_top[k, i] * (wrench[k] - wrench_eq[k])


@njit(cache=True, _nrt=False)
def comm_step(h, n_sub, disc, disc_half, model, inp, base, clock, q, qd, wrench, q_eq, wrench_eq, ledger,
              bed, geom, prm, p_ref, dem_acc, work, out):
    """One communication step of h [s] in n_sub equal sub-steps.

    inp (3, 6): base displacement, velocity, acceleration at the step start from the master;
    base (5, 6): the model's base rows [x, v, a, the last two steps' starting a], updated to
    the step end; clock (3,): [time, the last two step sizes] [s], updated. The energy that
    the master's correction of the extrapolated base velocity carries counts as work done by
    the base. work: (15, max(6, n)) scratch; out (24,): :func:`outputs` at the step end.
    """
    om2, c, phi_top, rigid_top, part, m_rigid = model
    e0 = _structure_energy(model, q, qd, base[1])
    for k in range(6):
        base[0, k] = inp[0, k]
        base[1, k] = inp[1, k]
        base[2, k] = inp[2, k]
    ledger[L_WORK_BASE] += _structure_energy(model, q, qd, base[1]) - e0
    jerk, snap = work[7], work[8]
    base_derivatives(base, clock, jerk, snap)
    dt = h / n_sub
    advance(n_sub, dt, disc, disc_half, om2, c, phi_top, rigid_top, part, m_rigid,
            base[0], base[1], base[2], jerk, snap, q, qd, wrench, ledger,
            bed, geom, prm, p_ref, dem_acc, work[:7], work[9:15])
    x, v, a = work[0], work[1], work[2]
    _base(base[0], base[1], base[2], jerk, snap, h, x, v, a)
    for k in range(6):
        base[4, k] = base[3, k]
        base[3, k] = base[2, k]
        base[0, k] = x[k]
        base[1, k] = v[k]
        base[2, k] = a[k]
    clock[0] += h
    clock[2] = clock[1]
    clock[1] = h
    outputs(model, base, q, qd, wrench, q_eq, wrench_eq, out)


@njit(cache=True)
def wall_speed(v_top, reach_m):
    """The guard's bound on the cell walls' speed [m/s]: the top platform's velocity (6,)
    [m/s, rad/s] at the payload CM, its translation plus its rotation times the cells' largest
    distance from the CM `reach_m` [m]."""
    vt = math.sqrt(v_top[0] * v_top[0] + v_top[1] * v_top[1] + v_top[2] * v_top[2])
    vr = math.sqrt(v_top[3] * v_top[3] + v_top[4] * v_top[4] + v_top[5] * v_top[5])
    return vt + vr * reach_m


@njit(cache=True)
def step_wall_speed(phi_top, rigid_top, qd, inp, h, reach_m, v_top):
    """:func:`wall_speed` of a communication step of h [s] from its start: the base's velocity
    and acceleration from inp (3, 6) bounded over the step, the platform's modal velocity qd
    (n,) now; v_top (6,) scratch, written with the bounding velocity [m/s, rad/s]."""
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += rigid_top[i, k] * (abs(inp[1, k]) + abs(inp[2, k]) * h)
        r = 0.0
        for m in range(qd.shape[0]):
            r += phi_top[i, m] * qd[m]
        v_top[i] = s + abs(r)
    return wall_speed(v_top, reach_m)


@njit(cache=True)
def leg_response(stroke_modal, stroke_rigid, hinge_modal, hinge_rigid, q, q_eq, xb, stroke):
    """The bellows' elongations into stroke (6,) [m] and the largest bending rotation across a
    flexural hinge [rad] (returned), both from equilibrium: the modal maps (6, n), (12, 3, n)
    times q - q_eq (n,) plus the rigid maps (6, 6), (12, 3, 6) times the base displacement xb
    (6,) [m, rad] (:class:`mgsp_core.structure.modal.ReducedModel`)."""
    n = q.shape[0]
    for i in range(stroke_modal.shape[0]):
        s = 0.0
        for m in range(n):
            s += stroke_modal[i, m] * (q[m] - q_eq[m])
        for k in range(6):
            s += stroke_rigid[i, k] * xb[k]
        stroke[i] = s
    worst = 0.0
    for h in range(hinge_modal.shape[0]):
        r2 = 0.0
        for a in range(3):
            s = 0.0
            for m in range(n):
                s += hinge_modal[h, a, m] * (q[m] - q_eq[m])
            for k in range(6):
                s += hinge_rigid[h, a, k] * xb[k]
            r2 += s * s
        worst = max(worst, r2)
    return math.sqrt(worst)


@njit(cache=True)
def contact_count(bed, prm):
    """Number of particle-particle and particle-wall contacts at the last DEM step."""
    n_c = 0
    for c in range(bed.cell_start.shape[0] - 1):
        n_c += cell_contacts(c, bed, prm)
    return n_c


@njit(cache=True)
def discretise(omega_rad_s, zeta, dt):
    """Exact second-order-hold discretisation (n, 10) of q'' + 2 zeta w q' + w^2 q = f0 + r tau
    + c tau^2 / 2 over dt [s]: rows [P11, P12, P21, P22, G0_1, G0_2, G1_1, G1_2, G2_1, G2_2],
    from the exponential of the augmented 5x5 system [q, q', f, r, c] (scaling and squaring,
    Taylor series to order 16)."""
    n = omega_rad_s.shape[0]
    out = np.empty((n, 10))
    a = np.zeros((5, 5))
    e = np.empty((5, 5))
    term = np.empty((5, 5))
    tmp = np.empty((5, 5))
    for m in range(n):
        w, z = omega_rad_s[m], zeta[m]
        a[:, :] = 0.0
        a[0, 1] = dt
        a[1, 0] = -w * w * dt
        a[1, 1] = -2.0 * z * w * dt
        a[1, 2] = dt
        a[2, 3] = dt
        a[3, 4] = dt
        norm = 0.0
        for i in range(5):
            row = 0.0
            for j in range(5):
                row += abs(a[i, j])
            norm = max(norm, row)
        squarings = 0
        while norm > 0.25:
            norm *= 0.5
            squarings += 1
        scale = 0.5 ** squarings
        for i in range(5):
            for j in range(5):
                a[i, j] *= scale
                e[i, j] = 1.0 if i == j else 0.0
                term[i, j] = e[i, j]
        for k in range(1, 17):
            for i in range(5):
                for j in range(5):
                    s_ = 0.0
                    for l in range(5):
                        s_ += term[i, l] * a[l, j]
                    tmp[i, j] = s_ / k
            for i in range(5):
                for j in range(5):
                    term[i, j] = tmp[i, j]
                    e[i, j] += tmp[i, j]
        for _ in range(squarings):
            for i in range(5):
                for j in range(5):
                    s_ = 0.0
                    for l in range(5):
                        s_ += e[i, l] * e[l, j]
                    tmp[i, j] = s_
            for i in range(5):
                for j in range(5):
                    e[i, j] = tmp[i, j]
        out[m, 0] = e[0, 0]
        out[m, 1] = e[0, 1]
        out[m, 2] = e[1, 0]
        out[m, 3] = e[1, 1]
        for r in range(3):
            out[m, 4 + 2 * r] = e[0, 2 + r]
            out[m, 5 + 2 * r] = e[1, 2 + r]
    return out

"""Numba kernels of the discrete element model (DEM) of the damping particles.

Plain ``@njit(cache=True)`` functions over SI arrays: no I/O, no configuration objects,
no allocation inside the step.  The thin layer :mod:`mgsp_core.particles.bed` builds the arrays.

Model (see ``docs/particles.md``): monodisperse spheres in closed hexagonal cells (six
wall planes, a floor and a ceiling), Hertz normal force with restitution damping (clipped
at zero, so never attractive), Mindlin tangential spring with history and Coulomb limit,
optional constant-directional-torque (CDT) rolling resistance, gravity -z, rotation.
Velocity Verlet (kick-drift-kick), forces from the half-step velocity as in LIGGGHTS.

Sleeping cells.  While a cell's walls accelerate less than what lifts its bed (downward,
``P_SLEEP_AV``) or slides it (horizontal, ``P_SLEEP_AH``), has done so for ``P_SLEEP_N``
steps in a row (so that a sine whose peaks cross a limit keeps it awake), and its particles
move with the walls to within ``P_SLEEP_V``, the cell sleeps: its particles follow the walls
rigidly and load them with their weight and inertia only (a rigid added mass), with no
contact search. Falling asleep sets the particles' velocities to the walls'; the kinetic
energy this changes is booked as normal-contact dissipation, so the ledger stays closed.
Asleep, a cell is carried by its particles' mass moments (``cell_mom``): their wrench and
energy follow from the walls' motion alone, and the particle arrays are brought to the
walls' pose only when the cell wakes, in the first step whose wall acceleration crosses a
limit. The contact state (overlaps, histories, Verlet list) is kept as it was.

Frames.  Each cell c has a *cell frame*: inertial, axes parallel to the platform frame
at rest, origin at the cell's rest centre ``cell_pos[c]`` (global, metres; its z is the
core mid-plane).  Particle positions ``x`` are in the cell frame of their cell.  The
platform is a rigid body moving by small rotation about ``p_ref``: a wall point p moves
to ``p + u[:3] + u[3:] x (p - p_ref)``.

Arrays.  ``bed`` is a :class:`Bed` of state and scratch arrays (fields :data:`BED_FIELDS`),
``geom`` a :class:`Geom` (fields :data:`GEOM_FIELDS`) and ``prm`` the float64 parameter
vector indexed by the ``P_*`` constants below.  Particles of cell c are
``cell_start[c]:cell_start[c+1]``.

One compilation per kernel.  Kernels call each other with run-time flags (``np.bool_``) and
signed cell indices (``np.int64`` inside ``prange`` loops, whose index is unsigned): numba
compiles a callee once more for every literal flag and every index type it is called with.

No reference counting on the step's path.  The kernels that run once or more per DEM step
(:func:`dem_step`, :func:`_all_cells`, :func:`_cell_step`, :func:`_reduce`, and
:func:`_shake_cell` for the prescribed shakes and the packings' settling) are compiled with
numba's runtime off (``_nrt=False``): they allocate nothing (an allocation there fails to
compile), and with it on each call increments and decrements the reference count of every
array of ``bed`` and ``geom`` it touches, about a hundred atomic operations per cell and step,
which was half the DEM's time on a bed of 15 particles per cell (docs/studies/speed-levers.md,
twenty-eighth session). The results are bitwise the same.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

# --- parameter vector indices (prm) --------------------------------------------------
P_R = 0  # particle radius [m]
P_M = 1  # particle mass [kg]
P_I = 2  # particle moment of inertia 2/5 m r^2 [kg m^2]
P_DT = 3  # time step [s]
P_G = 4  # gravity magnitude, acting along -z [m/s^2]
P_APO = 5  # inner apothem of the hexagon (centre to wall face) [m]
P_HH = 6  # half the inner cell height (mid-plane to face sheet) [m]
P_SKIN = 7  # Verlet-list skin [m]
# particle-particle (PP) and particle-wall (PW) contact coefficients, six each in this order:
#   F_el = KH d^1.5, damping force -GN d^0.25 v_n, S_t = ST d^0.5, gamma_t = GT d^0.25
P_KH_PP = 8
P_GN_PP = 9
P_ST_PP = 10
P_GT_PP = 11
P_MU_PP = 12
P_MUR_PP = 13  # rolling friction coefficient times R* [m]
P_KH_PW = 14
P_GN_PW = 15
P_ST_PW = 16
P_GT_PW = 17
P_MU_PW = 18
P_MUR_PW = 19  # rolling friction coefficient times R* [m]
# sleeping cells (see _calm): a quiet cell whose walls accelerate less than these limits moves
# as a rigid body with its walls, without contacts; 0 in P_SLEEP_V = never sleep
P_SLEEP_AV = 20  # downward wall acceleration below which a cell may sleep [m/s^2]
P_SLEEP_AH = 21  # horizontal wall acceleration below which a cell may sleep [m/s^2]
P_SLEEP_V = 22  # particle speed relative to the walls below which a cell is quiet [m/s]
P_SLEEP_N = 23  # steps a cell's walls must stay below the limits before it may sleep [-]
P_THREADS = 24  # numba threads the cells may be stepped on (see _parallel) [-]
N_PRM = 25

#: maximum number of Verlet neighbours j > i of one particle
MAX_NB = 32

# accumulator indices (acc)
A_WORK = 0  # work done by the walls on the particles [J]
A_DN = 1  # dissipated in normal contact damping [J]
A_DT = 2  # dissipated in tangential contacts (slip + damping) [J]
A_DR = 3  # dissipated by rolling resistance [J]

#: names of the arrays of a :class:`Bed`, in order
BED_FIELDS = (
    "x",  # (N,3) positions, cell frame [m]
    "v",  # (N,3) velocities [m/s]
    "w",  # (N,3) angular velocities [rad/s]
    "f",  # (N,3) force at the current time [N]
    "tq",  # (N,3) torque at the current time [N m]
    "nb",  # (N,MAX_NB) int32 Verlet neighbours j > i (same cell), -1 unused
    "nb_n",  # (N,) int32 number of neighbours
    "xi_p",  # (N,MAX_NB,3) tangential history of the pair (i, nb[i,s]) [m]
    "xi_w",  # (N,8,3) tangential history against the 6 walls, floor, ceiling [m]
    "x_ref",  # (N,3) position relative to the cell displacement at the last list build [m]
    "cell_start",  # (C+1,) int64 particle offsets
    "cell_un",  # (C,) normal elastic energy at the last force evaluation [J]
    "cell_ut",  # (C,) tangential spring energy at the last force evaluation [J]
    # (N,12) per-particle power accumulators of the contact loads (scratch): normal damping
    # force [0:3], tangential force [3:6], its torque [6:9], rolling couple [9:12]
    "acc_p",
    "cell_wr",  # (C,6) per-cell wrench on the walls, about the cell-frame origin (scratch)
    "cell_en",  # (C,4) per-cell energy increments of the last step, A_* order (scratch)
    "planes",  # (C,8,4) current wall planes: outward normal, offset (scratch)
    "nb_tmp",  # (C,MAX_NB) int32 (scratch)
    "xi_tmp",  # (C,MAX_NB,3) (scratch)
    "status",  # (C,) int32: 0 ok, 1 neighbour list overflow
    "sleep",  # (C,) int32: 1 the cell sleeps (moves rigidly with its walls), 0 awake
    "calm",  # (C,) int64: steps in a row the cell's walls have stayed below the sleep limits
    "cell_u",  # (C,6) the cell pose (displacement dc [m], rotation [rad]) the positions x are at
    # (C,12) a sleeping cell's walls at the last step: pose dc [m], rotation [rad], velocity of
    # the cell-frame origin [m/s], angular velocity [rad/s]
    "cell_wall",
    # (C,11) a sleeping cell's particles at pose cell_u: first moment sum m x [kg m], second
    # moments sum m x x^T (xx, yy, zz, xy, xz, yz) [kg m^2], energy at the last step [J],
    # contacts when it fell asleep
    "cell_mom",
    "overlap",  # (C,) largest contact overlap over the particle radius in the cell since reset [-]
)
#: fields that make up the restorable state (the rest is scratch)
STATE_FIELDS = ("x", "v", "w", "f", "tq", "nb", "nb_n", "xi_p", "xi_w", "x_ref",
                "cell_un", "cell_ut", "sleep", "calm", "cell_u", "cell_wall", "cell_mom", "overlap")
#: names of the arrays of a :class:`Geom`, in order
GEOM_FIELDS = (
    "cell_pos",  # (C,3) global rest position of each cell centre [m]
    "wall_n",  # (C,6,3) outward unit normals of the six walls, platform frame
    "weights",  # (C,) cells of the honeycomb each simulated cell stands for [-]
)

Bed = namedtuple("Bed", BED_FIELDS)
Bed.__doc__ = "The DEM's state and scratch arrays (see BED_FIELDS); updated in place."
Geom = namedtuple("Geom", GEOM_FIELDS)
Geom.__doc__ = "The cells' geometry and weights (see GEOM_FIELDS)."


@njit(cache=True)
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always")
def _cell_displacement(c, geom, p_ref, u):
    """Displacement (3) [m] of cell c's centre under the rigid motion u about p_ref."""
    rx, ry, rz = _cross(u[3], u[4], u[5], geom.cell_pos[c, 0] - p_ref[0],
                        geom.cell_pos[c, 1] - p_ref[1], geom.cell_pos[c, 2] - p_ref[2])
    return u[0] + rx, u[1] + ry, u[2] + rz


@njit(cache=True, inline="always")
def _material(yx, yy, yz, dcx, dcy, dcz, tx, ty, tz):
    """Reference position p (3) [m, cell frame] of the wall material that the linearised rigid
    motion ``p -> p + dc + t x p`` (displacement dc [m], rotation t [rad]) has carried to y [m]:
    ``p = (r - t x r + t (t . r)) / (1 + |t|^2)`` with ``r = y - dc`` (the exact inverse). The
    walls' velocity there is ``vc + o x p``, the time derivative of their position."""
    rx, ry, rz = yx - dcx, yy - dcy, yz - dcz
    ax, ay, az = _cross(tx, ty, tz, rx, ry, rz)
    tr = tx * rx + ty * ry + tz * rz
    k = 1.0 / (1.0 + tx * tx + ty * ty + tz * tz)
    return (rx - ax + tx * tr) * k, (ry - ay + ty * tr) * k, (rz - az + tz * tr) * k


@njit(cache=True)
def _cell_planes(c, geom, prm, p_ref, u, planes):
    """Wall planes of cell c displaced by the rigid motion u into planes[c]; returns the
    cell's displacement (3) [m]."""
    wall_n = geom.wall_n
    apo = prm[P_APO]
    hh = prm[P_HH]
    tx, ty, tz = u[3], u[4], u[5]
    dcx, dcy, dcz = _cell_displacement(c, geom, p_ref, u)
    for k in range(8):
        if k < 6:
            n0x, n0y, n0z = wall_n[c, k, 0], wall_n[c, k, 1], wall_n[c, k, 2]
            q0x, q0y, q0z = apo * n0x, apo * n0y, apo * n0z
        elif k == 6:
            n0x, n0y, n0z = 0.0, 0.0, -1.0
            q0x, q0y, q0z = 0.0, 0.0, -hh
        else:
            n0x, n0y, n0z = 0.0, 0.0, 1.0
            q0x, q0y, q0z = 0.0, 0.0, hh
        ax, ay, az = _cross(tx, ty, tz, n0x, n0y, n0z)
        nx, ny, nz = n0x + ax, n0y + ay, n0z + az
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        nx /= nn
        ny /= nn
        nz /= nn
        bx, by, bz = _cross(tx, ty, tz, q0x, q0y, q0z)
        qx = q0x + dcx + bx
        qy = q0y + dcy + by
        qz = q0z + dcz + bz
        planes[c, k, 0] = nx
        planes[c, k, 1] = ny
        planes[c, k, 2] = nz
        planes[c, k, 3] = nx * qx + ny * qy + nz * qz
    return dcx, dcy, dcz


@njit(cache=True)
def _rebuild(c, s0, s1, x, nb, nb_n, xi_p, x_ref, nb_tmp, xi_tmp, status, rc2, dcx, dcy, dcz):
    """Verlet list of cell c (pairs j > i closer than sqrt(rc2) [m]), carrying the tangential
    histories over; the cell displaced by dc [m]."""
    for i in range(s0, s1):
        cnt = 0
        for j in range(i + 1, s1):
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            if dx * dx + dy * dy + dz * dz < rc2:
                if cnt >= MAX_NB:
                    status[c] = 1
                    break
                nb_tmp[c, cnt] = j
                xi_tmp[c, cnt, 0] = 0.0
                xi_tmp[c, cnt, 1] = 0.0
                xi_tmp[c, cnt, 2] = 0.0
                for s in range(nb_n[i]):
                    if nb[i, s] == j:
                        xi_tmp[c, cnt, 0] = xi_p[i, s, 0]
                        xi_tmp[c, cnt, 1] = xi_p[i, s, 1]
                        xi_tmp[c, cnt, 2] = xi_p[i, s, 2]
                        break
                cnt += 1
        for s in range(cnt):
            nb[i, s] = nb_tmp[c, s]
            xi_p[i, s, 0] = xi_tmp[c, s, 0]
            xi_p[i, s, 1] = xi_tmp[c, s, 1]
            xi_p[i, s, 2] = xi_tmp[c, s, 2]
        for s in range(cnt, MAX_NB):
            nb[i, s] = -1
        nb_n[i] = cnt
        x_ref[i, 0] = x[i, 0] - dcx
        x_ref[i, 1] = x[i, 1] - dcy
        x_ref[i, 2] = x[i, 2] - dcz


@njit(cache=True, inline="always")
def _hertz_mindlin(delta, nx, ny, nz, vrx, vry, vrz, px, py, pz, kh, gn, stc, gtc, mu, dt):
    """One contact: Hertz normal force with restitution damping (clipped at zero) and the
    Mindlin tangential spring with history, projected on the current tangent plane, Coulomb
    limited. Overlap delta [m], unit normal n (towards the particle), relative velocity vr of
    the contact point [m/s], history p [m]. Returns (F_n, elastic part of F_n, damping part of
    F_n, F_t (3), the new history (3), tangential spring energy) in N, m, J."""
    vn = vrx * nx + vry * ny + vrz * nz
    vtx = vrx - vn * nx
    vty = vry - vn * ny
    vtz = vrz - vn * nz
    sd = math.sqrt(delta)
    qd = math.sqrt(sd)
    fel = kh * delta * sd
    fn = fel - gn * qd * vn
    if fn < 0.0:
        fn = 0.0
    pn = px * nx + py * ny + pz * nz
    px += dt * vtx - pn * nx
    py += dt * vty - pn * ny
    pz += dt * vtz - pn * nz
    st = stc * sd
    gt = gtc * qd
    ftx = -st * px - gt * vtx
    fty = -st * py - gt * vty
    ftz = -st * pz - gt * vtz
    ftm = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    flim = mu * fn
    if ftm > flim:
        sc = flim / ftm
        ftx *= sc
        fty *= sc
        ftz *= sc
        px = -ftx / st
        py = -fty / st
        pz = -ftz / st
    return fn, fel, fn - fel, ftx, fty, ftz, px, py, pz, 0.5 * st * (px * px + py * py + pz * pz)


@njit(cache=True, inline="always")
def _coefficients(prm, base):
    """The six contact coefficients ``prm[base:base+6]`` (``base`` P_KH_PP or P_KH_PW):
    (KH, GN, ST, GT, mu, mu_r R*) in SI units."""
    return prm[base], prm[base + 1], prm[base + 2], prm[base + 3], prm[base + 4], prm[base + 5]


# The per-contact helpers that write arrays (_load, _couple) are branch-free: numba's
# inlining of a function with array arguments and branches leaves reference counting in
# the contact loops (about a quarter slower).
@njit(cache=True, inline="always")
def _load(f, tq, acc_p, k, fn, fdn, nx, ny, nz, ftx, fty, ftz, cl):
    """Load particle k with a contact force: normal fn n [N] (n the unit normal towards k,
    fdn [N] its damping part) plus tangential ft [N], acting at ``x_k - cl n`` [m].  Adds the
    force and its torque to f and tq, and to ``acc_p[k]`` the damping force fdn n, ft and the
    torque.  Returns the force (3) [N]."""
    fx = fn * nx + ftx
    fy = fn * ny + fty
    fz = fn * nz + ftz
    cx, cy, cz = _cross(nx, ny, nz, ftx, fty, ftz)
    tx = -cl * cx
    ty = -cl * cy
    tz = -cl * cz
    f[k, 0] += fx
    f[k, 1] += fy
    f[k, 2] += fz
    tq[k, 0] += tx
    tq[k, 1] += ty
    tq[k, 2] += tz
    acc_p[k, 0] += fdn * nx
    acc_p[k, 1] += fdn * ny
    acc_p[k, 2] += fdn * nz
    acc_p[k, 3] += ftx
    acc_p[k, 4] += fty
    acc_p[k, 5] += ftz
    acc_p[k, 6] += tx
    acc_p[k, 7] += ty
    acc_p[k, 8] += tz
    return fx, fy, fz


@njit(cache=True, inline="always")
def _rolling(mur, fel, wrx, wry, wrz):
    """CDT rolling resistance: the couple -mr wr on a particle turning at wr [rad/s] relative to
    the body it touches, mr = mu_r R* F_el / |wr| [N m s/rad] (mur = mu_r R* [m], F_el the
    elastic normal force [N]).  Returns (whether a couple acts, mr)."""
    if mur > 0.0:
        wm = math.sqrt(wrx * wrx + wry * wry + wrz * wrz)
        if wm > 0.0:
            return True, mur * fel / wm
    return False, 0.0


@njit(cache=True, inline="always")
def _couple(tq, acc_p, k, mr, wrx, wry, wrz):
    """Load particle k with the rolling couple -mr wr [N m] (see :func:`_rolling`): to tq and
    ``acc_p[k]``."""
    tq[k, 0] -= mr * wrx
    tq[k, 1] -= mr * wry
    tq[k, 2] -= mr * wrz
    acc_p[k, 9] -= mr * wrx
    acc_p[k, 10] -= mr * wry
    acc_p[k, 11] -= mr * wrz


@njit(cache=True, inline="always")
def _kick_drift(s0, s1, x, v, w, f, tq, x_ref, prm, dcx, dcy, dcz):
    """First half kick (v, w from f, tq) and drift (x) of particles s0:s1 over the time step.

    Returns whether one of them moved more than half the skin relative to the cell (displaced
    by dc [m]) since the Verlet list was built.
    """
    dt = prm[P_DT]
    skin = prm[P_SKIN]
    hm = 0.5 * dt / prm[P_M]
    hi = 0.5 * dt / prm[P_I]
    lim2 = 0.25 * skin * skin
    need = False
    for i in range(s0, s1):
        for a in range(3):
            v[i, a] += hm * f[i, a]
            w[i, a] += hi * tq[i, a]
        x[i, 0] += dt * v[i, 0]
        x[i, 1] += dt * v[i, 1]
        x[i, 2] += dt * v[i, 2]
        ddx = x[i, 0] - dcx - x_ref[i, 0]
        ddy = x[i, 1] - dcy - x_ref[i, 1]
        ddz = x[i, 2] - dcz - x_ref[i, 2]
        if ddx * ddx + ddy * ddy + ddz * ddz > lim2:
            need = True
    return need


@njit(cache=True, inline="always")
def _clear_loads(s0, s1, f, tq, acc_p, prm):
    """Particles s0:s1: force = weight [N], torque and power accumulators zero."""
    m = prm[P_M]
    g = prm[P_G]
    for i in range(s0, s1):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
        f[i, 2] = -m * g
        for a in range(3):
            tq[i, a] = 0.0
        for a in range(12):
            acc_p[i, a] = 0.0


@njit(cache=True, inline="always")
def _pair_contacts(s0, s1, x, v, w, f, tq, acc_p, nb, nb_n, xi_p, prm):
    """Contacts of the Verlet pairs among particles s0:s1: the force law of
    :func:`_hertz_mindlin` and :func:`_rolling`, loaded on both particles by :func:`_load` and
    :func:`_couple`; the history of a pair apart is reset.  Returns their (normal elastic,
    tangential spring) energy [J] and the largest overlap [m]."""
    r = prm[P_R]
    dt = prm[P_DT]
    kh, gn, stc, gtc, mu, mur = _coefficients(prm, P_KH_PP)
    d2max = 4.0 * r * r
    un = 0.0
    ut = 0.0
    dmax = 0.0
    for i in range(s0, s1):
        for s in range(nb_n[i]):
            j = nb[i, s]
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= d2max:
                xi_p[i, s, 0] = 0.0
                xi_p[i, s, 1] = 0.0
                xi_p[i, s, 2] = 0.0
                continue
            dist = math.sqrt(d2)
            nx = dx / dist
            ny = dy / dist
            nz = dz / dist
            delta = 2.0 * r - dist
            dmax = max(dmax, delta)
            cl = r - 0.5 * delta
            # relative velocity of i's contact point with respect to j's
            sx = w[i, 0] + w[j, 0]
            sy = w[i, 1] + w[j, 1]
            sz = w[i, 2] + w[j, 2]
            qx, qy, qz = _cross(sx, sy, sz, nx, ny, nz)
            vrx = v[i, 0] - v[j, 0] - cl * qx
            vry = v[i, 1] - v[j, 1] - cl * qy
            vrz = v[i, 2] - v[j, 2] - cl * qz
            fn, fel, fdn, ftx, fty, ftz, px, py, pz, e_t = _hertz_mindlin(
                delta, nx, ny, nz, vrx, vry, vrz, xi_p[i, s, 0], xi_p[i, s, 1], xi_p[i, s, 2],
                kh, gn, stc, gtc, mu, dt)
            un += 0.4 * fel * delta
            xi_p[i, s, 0] = px
            xi_p[i, s, 1] = py
            xi_p[i, s, 2] = pz
            ut += e_t
            # on i, and the reaction on j: the same law seen from j (normal -n, force -F_t)
            _load(f, tq, acc_p, i, fn, fdn, nx, ny, nz, ftx, fty, ftz, cl)
            _load(f, tq, acc_p, j, fn, fdn, -nx, -ny, -nz, -ftx, -fty, -ftz, cl)
            wrx = w[i, 0] - w[j, 0]
            wry = w[i, 1] - w[j, 1]
            wrz = w[i, 2] - w[j, 2]
            rolls, mr = _rolling(mur, fel, wrx, wry, wrz)
            if rolls:
                _couple(tq, acc_p, i, mr, wrx, wry, wrz)
                _couple(tq, acc_p, j, mr, -wrx, -wry, -wrz)
    return un, ut, dmax


@njit(cache=True, inline="always")
def _wall_contacts(c, s0, s1, x, v, w, f, tq, acc_p, xi_w, planes, cell_wr, prm, vcx, vcy, vcz,
                   ox, oy, oz, dcx, dcy, dcz, tx, ty, tz, un, ut):
    """Contacts of particles s0:s1 with the walls, floor and ceiling of cell c (``planes[c]``),
    as in :func:`_pair_contacts` (the walls of the particle material); the history of a wall
    apart is reset.

    The walls move rigidly: displaced by dc [m] and turned by t [rad], velocity vc [m/s] of
    the material at the cell-frame origin, angular velocity o [rad/s] (:func:`_material`).
    Writes the particles' wrench on the walls into ``cell_wr[c]`` [N, N m]: the force and
    its moment about the cell-frame origin at the contact points' reference positions (the
    generalised force of the walls' rigid motion, so that its power is the walls' work).
    Continues the energies un, ut [J] of :func:`_pair_contacts`; returns (un, ut, power of
    the walls on the particles [W], wall-side parts of the normal, tangential and rolling
    dissipation powers [W], the largest overlap [m]).
    """
    r = prm[P_R]
    dt = prm[P_DT]
    kh, gn, stc, gtc, mu, mur = _coefficients(prm, P_KH_PW)
    win = 0.0
    dn_w = 0.0
    wt_w = 0.0
    dr_w = 0.0
    dmax = 0.0
    fwx = 0.0
    fwy = 0.0
    fwz = 0.0
    mwx = 0.0
    mwy = 0.0
    mwz = 0.0
    for i in range(s0, s1):
        for k in range(8):
            pnx = planes[c, k, 0]
            pny = planes[c, k, 1]
            pnz = planes[c, k, 2]
            delta = r - (planes[c, k, 3] - (pnx * x[i, 0] + pny * x[i, 1] + pnz * x[i, 2]))
            if delta <= 0.0:
                xi_w[i, k, 0] = 0.0
                xi_w[i, k, 1] = 0.0
                xi_w[i, k, 2] = 0.0
                continue
            dmax = max(dmax, delta)
            nx = -pnx
            ny = -pny
            nz = -pnz
            cl = r - delta
            # contact point and the wall's velocity there
            ycx = x[i, 0] - cl * nx
            ycy = x[i, 1] - cl * ny
            ycz = x[i, 2] - cl * nz
            pcx, pcy, pcz = _material(ycx, ycy, ycz, dcx, dcy, dcz, tx, ty, tz)
            ax, ay, az = _cross(ox, oy, oz, pcx, pcy, pcz)
            vwx = vcx + ax
            vwy = vcy + ay
            vwz = vcz + az
            qx, qy, qz = _cross(w[i, 0], w[i, 1], w[i, 2], nx, ny, nz)
            vrx = v[i, 0] - cl * qx - vwx
            vry = v[i, 1] - cl * qy - vwy
            vrz = v[i, 2] - cl * qz - vwz
            fn, fel, fdn, ftx, fty, ftz, px, py, pz, e_t = _hertz_mindlin(
                delta, nx, ny, nz, vrx, vry, vrz, xi_w[i, k, 0], xi_w[i, k, 1], xi_w[i, k, 2],
                kh, gn, stc, gtc, mu, dt)
            un += 0.4 * fel * delta
            xi_w[i, k, 0] = px
            xi_w[i, k, 1] = py
            xi_w[i, k, 2] = pz
            ut += e_t
            fx, fy, fz = _load(f, tq, acc_p, i, fn, fdn, nx, ny, nz, ftx, fty, ftz, cl)
            win += fx * vwx + fy * vwy + fz * vwz
            dn_w += fdn * (nx * vwx + ny * vwy + nz * vwz)
            wt_w += ftx * vwx + fty * vwy + ftz * vwz
            # reaction on the wall: -F at the contact point
            fwx -= fx
            fwy -= fy
            fwz -= fz
            bx, by, bz = _cross(pcx, pcy, pcz, fx, fy, fz)
            mwx -= bx
            mwy -= by
            mwz -= bz
            wrx = w[i, 0] - ox
            wry = w[i, 1] - oy
            wrz = w[i, 2] - oz
            rolls, mr = _rolling(mur, fel, wrx, wry, wrz)
            if rolls:
                _couple(tq, acc_p, i, mr, wrx, wry, wrz)
                # the couple on the particle does work through the wall's rotation
                pw = -mr * (wrx * ox + wry * oy + wrz * oz)
                win += pw
                dr_w += pw
                mwx += mr * wrx
                mwy += mr * wry
                mwz += mr * wrz
    cell_wr[c, 0] = fwx
    cell_wr[c, 1] = fwy
    cell_wr[c, 2] = fwz
    cell_wr[c, 3] = mwx
    cell_wr[c, 4] = mwy
    cell_wr[c, 5] = mwz
    return un, ut, win, dn_w, wt_w, dr_w, dmax


@njit(cache=True, inline="always")
def _kick_and_ledger(c, s0, s1, v, w, f, tq, acc_p, cell_en, cell_ut, prm, win, dn_w, wt_w, dr_w,
                     ut):
    """Second half kick of particles s0:s1, then the step's energy increments of cell c into
    ``cell_en[c]`` [J]: the particle-side powers taken with the synchronous velocities
    (exact regrouped trapezoid) plus the wall-side powers win, dn_w, wt_w, dr_w [W] of
    :func:`_wall_contacts`; the tangential part less the change of spring energy (ut, the
    new one [J], against ``cell_ut[c]``)."""
    dt = prm[P_DT]
    hm = 0.5 * dt / prm[P_M]
    hi = 0.5 * dt / prm[P_I]
    pdn = 0.0
    pwt = 0.0
    pdr = 0.0
    for i in range(s0, s1):
        for a in range(3):
            v[i, a] += hm * f[i, a]
            w[i, a] += hi * tq[i, a]
        pdn += acc_p[i, 0] * v[i, 0] + acc_p[i, 1] * v[i, 1] + acc_p[i, 2] * v[i, 2]
        pwt += (acc_p[i, 3] * v[i, 0] + acc_p[i, 4] * v[i, 1] + acc_p[i, 5] * v[i, 2]
                + acc_p[i, 6] * w[i, 0] + acc_p[i, 7] * w[i, 1] + acc_p[i, 8] * w[i, 2])
        pdr += acc_p[i, 9] * w[i, 0] + acc_p[i, 10] * w[i, 1] + acc_p[i, 11] * w[i, 2]
    cell_en[c, A_WORK] = win * dt
    cell_en[c, A_DN] = (dn_w - pdn) * dt
    # tangential: minus the work on the relative motion, less the spring energy stored
    cell_en[c, A_DT] = (wt_w - pwt) * dt - (ut - cell_ut[c])
    cell_en[c, A_DR] = (dr_w - pdr) * dt


@njit(cache=True, inline="always")
def _calm(c, geom, prm, p_ref, udd):
    """Whether cell c's walls, accelerating with the platform's udd (6,) [m/s^2, rad/s^2],
    stay below the sleep limits everywhere in the cell (its corners bound the rotation's
    share)."""
    lx = geom.cell_pos[c, 0] - p_ref[0]
    ly = geom.cell_pos[c, 1] - p_ref[1]
    lz = geom.cell_pos[c, 2] - p_ref[2]
    bx, by, bz = _cross(udd[3], udd[4], udd[5], lx, ly, lz)
    corner = math.sqrt(4.0 / 3.0 * prm[P_APO] * prm[P_APO] + prm[P_HH] * prm[P_HH])
    spin = math.sqrt(udd[3] * udd[3] + udd[4] * udd[4] + udd[5] * udd[5]) * corner
    ax = udd[0] + bx
    ay = udd[1] + by
    az = udd[2] + bz
    return (-az + spin < prm[P_SLEEP_AV]
            and math.sqrt(ax * ax + ay * ay) + spin < prm[P_SLEEP_AH])


@njit(cache=True, inline="always")
def _quiet(s0, s1, v, x, prm, vcx, vcy, vcz, ox, oy, oz, dcx, dcy, dcz, tx, ty, tz):
    """Whether every particle s0:s1 moves with the walls (pose dc, t; velocity vc at the
    cell-frame origin, angular velocity o; :func:`_material`) to within the sleep speed."""
    lim2 = prm[P_SLEEP_V] * prm[P_SLEEP_V]
    for i in range(s0, s1):
        px, py, pz = _material(x[i, 0], x[i, 1], x[i, 2], dcx, dcy, dcz, tx, ty, tz)
        ax, ay, az = _cross(ox, oy, oz, px, py, pz)
        rx = v[i, 0] - vcx - ax
        ry = v[i, 1] - vcy - ay
        rz = v[i, 2] - vcz - az
        if rx * rx + ry * ry + rz * rz > lim2:
            return False
    return True


@njit(cache=True, inline="always")
def _first_moment(c, bed, prm, dcx, dcy, dcz, tx, ty, tz):
    """Sum m x [kg m] of sleeping cell c's particles carried rigidly from the pose cell_u to
    the pose dc [m], rotation t [rad] (x -> x + delta dc + delta t x (x - dc_u))."""
    cu = bed.cell_u
    mom = bed.cell_mom
    mass = prm[P_M] * (bed.cell_start[c + 1] - bed.cell_start[c])
    rx, ry, rz = _cross(tx - cu[c, 3], ty - cu[c, 4], tz - cu[c, 5], mom[c, 0] - mass * cu[c, 0],
                        mom[c, 1] - mass * cu[c, 1], mom[c, 2] - mass * cu[c, 2])
    return (mom[c, 0] + mass * (dcx - cu[c, 0]) + rx, mom[c, 1] + mass * (dcy - cu[c, 1]) + ry,
            mom[c, 2] + mass * (dcz - cu[c, 2]) + rz)


@njit(cache=True, inline="always")
def _inertia_times(bed, prm, c, ax, ay, az):
    """J a for sleeping cell c's particles about its centre at the pose cell_u (levers
    x - dc_u): ``sum m (p x (a x p))``, p = x - dc_u, from the mass moments at that pose."""
    mom = bed.cell_mom
    qxx, qyy, qzz, qxy, qxz, qyz = mom[c, 3], mom[c, 4], mom[c, 5], mom[c, 6], mom[c, 7], mom[c, 8]
    jx = (qyy + qzz) * ax - qxy * ay - qxz * az
    jy = (qxx + qzz) * ay - qxy * ax - qyz * az
    jz = (qxx + qyy) * az - qxz * ax - qyz * ay
    # shift from the cell-frame origin to dc_u: - d x (a x S) - S x (a x d) + M d x (a x d)
    mass = prm[P_M] * (bed.cell_start[c + 1] - bed.cell_start[c])
    dx, dy, dz = bed.cell_u[c, 0], bed.cell_u[c, 1], bed.cell_u[c, 2]
    sx, sy, sz = mom[c, 0], mom[c, 1], mom[c, 2]
    bx, by, bz = _cross(ax, ay, az, sx, sy, sz)
    px, py, pz = _cross(dx, dy, dz, bx, by, bz)
    bx, by, bz = _cross(ax, ay, az, dx, dy, dz)
    qx, qy, qz = _cross(sx - mass * dx, sy - mass * dy, sz - mass * dz, bx, by, bz)
    return jx - px - qx, jy - py - qy, jz - pz - qz


@njit(cache=True, inline="always")
def _rigid_energy(c, bed, geom, prm):
    """Kinetic (translation, rotation) and gravitational energy [J] of sleeping cell c's
    particles moving rigidly with its walls at ``cell_wall[c]`` (velocity vc + o x (x - dc))."""
    cw = bed.cell_wall
    n = bed.cell_start[c + 1] - bed.cell_start[c]
    mass = prm[P_M] * n
    sx, sy, sz = _first_moment(c, bed, prm, cw[c, 0], cw[c, 1], cw[c, 2], cw[c, 3], cw[c, 4], cw[c, 5])
    vx, vy, vz, ox, oy, oz = cw[c, 6], cw[c, 7], cw[c, 8], cw[c, 9], cw[c, 10], cw[c, 11]
    px, py, pz = _cross(ox, oy, oz, sx - mass * cw[c, 0], sy - mass * cw[c, 1], sz - mass * cw[c, 2])
    jx, jy, jz = _inertia_times(bed, prm, c, ox, oy, oz)
    kt = 0.5 * mass * (vx * vx + vy * vy + vz * vz) + vx * px + vy * py + vz * pz \
        + 0.5 * (ox * jx + oy * jy + oz * jz)
    kr = 0.5 * n * prm[P_I] * (ox * ox + oy * oy + oz * oz)
    return kt, kr, prm[P_G] * (sz + mass * geom.cell_pos[c, 2])


@njit(cache=True, inline="always")
def _keep_wall(c, cell_wall, dcx, dcy, dcz, u, vcx, vcy, vcz, ox, oy, oz):
    _keep_cell_u(c, cell_wall, dcx, dcy, dcz, u)
    cell_wall[c, 6] = vcx
    cell_wall[c, 7] = vcy
    cell_wall[c, 8] = vcz
    cell_wall[c, 9] = ox
    cell_wall[c, 10] = oy
    cell_wall[c, 11] = oz


@njit(cache=True, inline="always")
def _sleep_step(c, bed, geom, prm, p_ref, u, udd, dcx, dcy, dcz, vcx, vcy, vcz, ox, oy, oz):
    """Sleeping cell c follows its walls to the pose dc [m], rotation u[3:] [rad], velocity vc
    at the cell-frame origin [m/s], angular velocity o [rad/s], acceleration udd of the
    platform: the walls carry the particles' weight and what their rigid motion needs, and do
    the work that changes the particles' kinetic and potential energy (from the mass moments;
    the particle arrays stay at the pose cell_u)."""
    mom = bed.cell_mom
    n = bed.cell_start[c + 1] - bed.cell_start[c]
    mass = prm[P_M] * n
    g = prm[P_G]
    bx, by, bz = _cross(udd[3], udd[4], udd[5], geom.cell_pos[c, 0] - p_ref[0],
                        geom.cell_pos[c, 1] - p_ref[1], geom.cell_pos[c, 2] - p_ref[2])
    acx = udd[0] + bx
    acy = udd[1] + by
    acz = udd[2] + bz
    sx, sy, sz = _first_moment(c, bed, prm, dcx, dcy, dcz, u[3], u[4], u[5])
    sx -= mass * dcx  # about the cell's centre: levers x - dc
    sy -= mass * dcy
    sz -= mass * dcz
    # load on the particles less their weight: sum m (a_c + alpha x (x - dc)) + m g e_z
    qx, qy, qz = _cross(udd[3], udd[4], udd[5], sx, sy, sz)
    fx = mass * acx + qx
    fy = mass * acy + qy
    fz = mass * (acz + g) + qz
    # its moment at the levers x - dc: S x (a_c + g e_z) + J alpha + spin
    mx, my, mz = _cross(sx, sy, sz, acx, acy, acz + g)
    jx, jy, jz = _inertia_times(bed, prm, c, udd[3], udd[4], udd[5])
    ip = n * prm[P_I]
    cw = bed.cell_wr
    cw[c, 0] = -fx
    cw[c, 1] = -fy
    cw[c, 2] = -fz
    cw[c, 3] = -(mx + jx + ip * udd[3])
    cw[c, 4] = -(my + jy + ip * udd[4])
    cw[c, 5] = -(mz + jz + ip * udd[5])
    _keep_wall(c, bed.cell_wall, dcx, dcy, dcz, u, vcx, vcy, vcz, ox, oy, oz)
    kt, kr, pe = _rigid_energy(c, bed, geom, prm)
    e = kt + kr + pe
    bed.cell_en[c, A_WORK] = e - mom[c, 9]
    mom[c, 9] = e


@njit(cache=True, inline="always")
def _wake(c, s0, s1, bed):
    """Bring sleeping cell c's particles to its walls' last pose and velocity
    (``cell_wall[c]``), the pose they are at (``cell_u[c]``) updated."""
    x, v, w = bed.x, bed.v, bed.w
    cu = bed.cell_u
    cw = bed.cell_wall
    ddx = cw[c, 0] - cu[c, 0]
    ddy = cw[c, 1] - cu[c, 1]
    ddz = cw[c, 2] - cu[c, 2]
    dtx = cw[c, 3] - cu[c, 3]
    dty = cw[c, 4] - cu[c, 4]
    dtz = cw[c, 5] - cu[c, 5]
    for i in range(s0, s1):
        rx, ry, rz = _cross(dtx, dty, dtz, x[i, 0] - cu[c, 0], x[i, 1] - cu[c, 1], x[i, 2] - cu[c, 2])
        x[i, 0] += ddx + rx
        x[i, 1] += ddy + ry
        x[i, 2] += ddz + rz
        px, py, pz = _material(x[i, 0], x[i, 1], x[i, 2], cw[c, 0], cw[c, 1], cw[c, 2], cw[c, 3], cw[c, 4],
                               cw[c, 5])
        qx, qy, qz = _cross(cw[c, 9], cw[c, 10], cw[c, 11], px, py, pz)
        v[i, 0] = cw[c, 6] + qx
        v[i, 1] = cw[c, 7] + qy
        v[i, 2] = cw[c, 8] + qz
        w[i, 0] = cw[c, 9]
        w[i, 1] = cw[c, 10]
        w[i, 2] = cw[c, 11]
    for k in range(6):
        cu[c, k] = cw[c, k]


@njit(cache=True, _nrt=False)
def _cell_step(c, bed, geom, prm, p_ref, u, ud, udd, advance):
    """One velocity-Verlet step of cell c's particles, the walls at u, moving with ud and
    accelerating with udd (see :func:`dem_step`), or, when not ``advance``, the loads at the
    current state only. A sleeping cell moves rigidly (:func:`_sleep_step`) until ``udd``
    crosses a sleep limit; an awake one falls asleep after a step that ends calm and quiet.

    Writes the cell's wall wrench ``cell_wr[c]``, its energy increments ``cell_en[c]``
    (zero when not advancing) and its elastic energies ``cell_un[c]``, ``cell_ut[c]``.
    """
    x, v, w, f, tq, acc_p = bed.x, bed.v, bed.w, bed.f, bed.tq, bed.acc_p
    cell_un, cell_ut, cell_wr, cell_en, planes = (bed.cell_un, bed.cell_ut, bed.cell_wr,
                                                  bed.cell_en, bed.planes)
    cell_pos = geom.cell_pos
    s0 = bed.cell_start[c]
    s1 = bed.cell_start[c + 1]
    for k in range(6):
        cell_wr[c, k] = 0.0
    for k in range(4):
        cell_en[c, k] = 0.0
    if s1 == s0:
        return
    # velocity of the cell-frame origin and angular velocity of the walls
    ox, oy, oz = ud[3], ud[4], ud[5]
    ex, ey, ez = _cross(ox, oy, oz, cell_pos[c, 0] - p_ref[0], cell_pos[c, 1] - p_ref[1],
                        cell_pos[c, 2] - p_ref[2])
    vcx = ud[0] + ex
    vcy = ud[1] + ey
    vcz = ud[2] + ez
    sleeps = advance and prm[P_SLEEP_V] > 0.0
    calm = sleeps and _calm(c, geom, prm, p_ref, udd)
    if sleeps:
        bed.calm[c] = bed.calm[c] + 1 if calm else 0
    if sleeps and bed.sleep[c] == 1:
        if calm:  # (the cell's wall planes are not needed: they are made when it wakes)
            dcx, dcy, dcz = _cell_displacement(c, geom, p_ref, u)
            _sleep_step(c, bed, geom, prm, p_ref, u, udd, dcx, dcy, dcz, vcx, vcy, vcz, ox, oy, oz)
            return
        _wake(c, s0, s1, bed)
        bed.sleep[c] = 0
    dcx, dcy, dcz = _cell_planes(c, geom, prm, p_ref, u, planes)
    if advance:
        need = _kick_drift(s0, s1, x, v, w, f, tq, bed.x_ref, prm, dcx, dcy, dcz)
    else:
        need = True
    if need:
        rc = 2.0 * prm[P_R] + prm[P_SKIN]
        _rebuild(c, s0, s1, x, bed.nb, bed.nb_n, bed.xi_p, bed.x_ref, bed.nb_tmp, bed.xi_tmp,
                 bed.status, rc * rc, dcx, dcy, dcz)
    _clear_loads(s0, s1, f, tq, acc_p, prm)
    un, ut, d_pair = _pair_contacts(s0, s1, x, v, w, f, tq, acc_p, bed.nb, bed.nb_n, bed.xi_p, prm)
    un, ut, win, dn_w, wt_w, dr_w, d_wall = _wall_contacts(
        c, s0, s1, x, v, w, f, tq, acc_p, bed.xi_w, planes, cell_wr, prm, vcx, vcy, vcz, ox, oy, oz,
        dcx, dcy, dcz, u[3], u[4], u[5], un, ut)
    bed.overlap[c] = max(bed.overlap[c], max(d_pair, d_wall) / prm[P_R])
    if advance:
        _kick_and_ledger(c, s0, s1, v, w, f, tq, acc_p, cell_en, cell_ut, prm, win, dn_w, wt_w,
                         dr_w, ut)
    cell_un[c] = un
    cell_ut[c] = ut
    if advance:
        _keep_cell_u(c, bed.cell_u, dcx, dcy, dcz, u)
    if calm and bed.calm[c] >= prm[P_SLEEP_N] and _quiet(s0, s1, v, x, prm, vcx, vcy, vcz, ox, oy, oz,
                                                         dcx, dcy, dcz, u[3], u[4], u[5]):
        _fall_asleep(c, s0, s1, bed, geom, prm, u, dcx, dcy, dcz, vcx, vcy, vcz, ox, oy, oz)


@njit(cache=True)
def cell_contacts(c, bed, prm):
    """Particle-particle and particle-wall contacts of cell c at the last DEM step (for a
    sleeping cell, when it fell asleep: its contacts do not change)."""
    if bed.sleep[c] == 1:
        return int(bed.cell_mom[c, 10])
    x, nb, nb_n, planes = bed.x, bed.nb, bed.nb_n, bed.planes
    r = prm[P_R]
    n_c = 0
    for i in range(bed.cell_start[c], bed.cell_start[c + 1]):
        for s in range(nb_n[i]):
            j = nb[i, s]
            d2 = 0.0
            for k in range(3):
                d2 += (x[i, k] - x[j, k]) ** 2
            if d2 < 4.0 * r * r:
                n_c += 1
        for w in range(8):
            d = planes[c, w, 0] * x[i, 0] + planes[c, w, 1] * x[i, 1] + planes[c, w, 2] * x[i, 2]
            if d - planes[c, w, 3] > -r:
                n_c += 1
    return n_c


@njit(cache=True, inline="always")
def _fall_asleep(c, s0, s1, bed, geom, prm, u, dcx, dcy, dcz, vcx, vcy, vcz, ox, oy, oz):
    """Put cell c to sleep at the walls' pose (displacement dc [m], rotation u[3:] [rad]):
    give particles s0:s1 the walls' velocity (vc at the cell-frame origin, angular velocity
    o), the kinetic energy this removes [J] booked as normal dissipation; record the walls in
    ``cell_wall[c]`` and the particles' mass moments, contacts and energy in ``cell_mom[c]``."""
    x, v, w = bed.x, bed.v, bed.w
    mom = bed.cell_mom
    m = prm[P_M]
    ip = prm[P_I]
    de = 0.0
    for k in range(9):
        mom[c, k] = 0.0
    for i in range(s0, s1):
        px, py, pz = _material(x[i, 0], x[i, 1], x[i, 2], dcx, dcy, dcz, u[3], u[4], u[5])
        ax, ay, az = _cross(ox, oy, oz, px, py, pz)
        rx = vcx + ax
        ry = vcy + ay
        rz = vcz + az
        de += 0.5 * m * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
                         - rx * rx - ry * ry - rz * rz)
        de += 0.5 * ip * (w[i, 0] * w[i, 0] + w[i, 1] * w[i, 1] + w[i, 2] * w[i, 2]
                          - ox * ox - oy * oy - oz * oz)
        v[i, 0] = rx
        v[i, 1] = ry
        v[i, 2] = rz
        w[i, 0] = ox
        w[i, 1] = oy
        w[i, 2] = oz
        mom[c, 0] += m * x[i, 0]
        mom[c, 1] += m * x[i, 1]
        mom[c, 2] += m * x[i, 2]
        mom[c, 3] += m * x[i, 0] * x[i, 0]
        mom[c, 4] += m * x[i, 1] * x[i, 1]
        mom[c, 5] += m * x[i, 2] * x[i, 2]
        mom[c, 6] += m * x[i, 0] * x[i, 1]
        mom[c, 7] += m * x[i, 0] * x[i, 2]
        mom[c, 8] += m * x[i, 1] * x[i, 2]
    bed.cell_en[c, A_DN] += de
    mom[c, 10] = cell_contacts(c, bed, prm)
    _keep_wall(c, bed.cell_wall, dcx, dcy, dcz, u, vcx, vcy, vcz, ox, oy, oz)
    kt, kr, pe = _rigid_energy(c, bed, geom, prm)
    mom[c, 9] = kt + kr + pe
    bed.sleep[c] = 1


@njit(cache=True, inline="always")
def _keep_cell_u(c, cell_u, dcx, dcy, dcz, u):
    """cell_u[c, :6] = the pose: displacement dc [m], rotation u[3:] [rad]."""
    cell_u[c, 0] = dcx
    cell_u[c, 1] = dcy
    cell_u[c, 2] = dcz
    cell_u[c, 3] = u[3]
    cell_u[c, 4] = u[4]
    cell_u[c, 5] = u[5]


@njit(cache=True)
def _parallel(bed, prm):
    """Whether the bed's cells are stepped in parallel: more than one cell and more than one
    thread in ``prm[P_THREADS]`` (the layer decides: ``bed.contact_parameters`` writes the
    caller's ``numba.get_num_threads()`` there, ``bed.build_bed`` 1 for a bed of fewer than
    ``bed.PARALLEL_MIN_PARTICLES`` particles, and the coupled simulator's ``ThreadChoice``
    sets it before each communication step). Serial and parallel stepping give bitwise the same result."""
    ncell = bed.cell_start.shape[0] - 1
    return ncell > 1 and prm[P_THREADS] > 1.0


@njit(cache=True, parallel=True)
def _all_cells_parallel(bed, geom, prm, p_ref, u, ud, udd, advance):
    for c in prange(bed.cell_start.shape[0] - 1):
        _cell_step(np.int64(c), bed, geom, prm, p_ref, u, ud, udd, advance)


@njit(cache=True, _nrt=False)
def _all_cells(bed, geom, prm, p_ref, u, ud, udd, advance):
    if _parallel(bed, prm):
        _all_cells_parallel(bed, geom, prm, p_ref, u, ud, udd, advance)
    else:
        for c in range(bed.cell_start.shape[0] - 1):
            _cell_step(c, bed, geom, prm, p_ref, u, ud, udd, advance)


@njit(cache=True, _nrt=False)
def _reduce(bed, geom, p_ref, out, acc, accumulate):
    """Sum the per-cell wrenches and energies, times the weights, in cell order."""
    cell_wr = bed.cell_wr
    cell_en = bed.cell_en
    cell_pos = geom.cell_pos
    weights = geom.weights
    for k in range(6):
        out[k] = 0.0
    for c in range(cell_wr.shape[0]):
        wt = weights[c]
        fx = cell_wr[c, 0]
        fy = cell_wr[c, 1]
        fz = cell_wr[c, 2]
        lx = cell_pos[c, 0] - p_ref[0]
        ly = cell_pos[c, 1] - p_ref[1]
        lz = cell_pos[c, 2] - p_ref[2]
        mx, my, mz = _cross(lx, ly, lz, fx, fy, fz)
        out[0] += wt * fx
        out[1] += wt * fy
        out[2] += wt * fz
        out[3] += wt * (cell_wr[c, 3] + mx)
        out[4] += wt * (cell_wr[c, 4] + my)
        out[5] += wt * (cell_wr[c, 5] + mz)
        if accumulate:
            for k in range(4):
                acc[k] += wt * cell_en[c, k]


@njit(cache=True, _nrt=False)
def dem_step(bed, geom, prm, p_ref, u, ud, udd, out, acc):
    """Advance every cell's particles one DEM step of ``prm[P_DT]`` seconds.

    Callable from other ``@njit`` code.  Parallel over cells; bitwise deterministic.

    Parameters
    ----------
    bed : Bed
        The bed state and scratch arrays (:data:`BED_FIELDS`); updated in place.
    geom : Geom
        ``cell_pos`` (C,3) [m] global rest position of each cell centre, ``wall_n`` (C,6,3)
        outward unit normals of the six walls in the platform frame, ``weights`` (C,) [-].
    prm : ndarray, (N_PRM,)
        Parameter vector (``P_*`` indices), SI units.
    p_ref : ndarray, (3,)
        Reference point of the platform motion, global rest position [m].
    u : ndarray, (6,)
        Platform displacement at the END of the step, ``[ux, uy, uz, rx, ry, rz]``
        [m, rad], small rotation about ``p_ref``.
    ud : ndarray, (6,)
        Platform velocity at the end of the step [m/s, rad/s].
    udd : ndarray, (6,)
        Platform acceleration at the end of the step [m/s^2, rad/s^2] (decides which cells
        sleep).
    out : ndarray, (6,)
        Written: wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` [N, N m] that the particles exert on
        the platform at the end of the step, all cells times their weights: the generalised
        force of the platform's linearised rigid motion u about p_ref (moments at the
        contact points' reference positions, so that ``out . ud`` is the walls' power on the
        particles).  Includes the particles' weight.
    acc : ndarray, (4,)
        Incremented (weighted): ``[work done by the walls on the particles, dissipated in
        normal damping, dissipated in tangential contacts, dissipated by rolling]`` [J].
    """
    _all_cells(bed, geom, prm, p_ref, u, ud, udd, np.bool_(True))
    _reduce(bed, geom, p_ref, out, acc, np.bool_(True))


@njit(cache=True)
def dem_prime(bed, geom, prm, p_ref, u, ud, out):
    """Evaluate the forces at the current state without advancing (before the first step)."""
    _all_cells(bed, geom, prm, p_ref, u, ud, ud, np.bool_(False))
    _reduce(bed, geom, p_ref, out, out, np.bool_(False))


@njit(cache=True)
def _cell_energy(c, bed, geom, prm, wt):
    """Energies of cell c times its weight wt [-]: (translational kinetic, rotational
    kinetic, gravitational potential (z of the global rest frame), normal elastic,
    tangential spring) [J]; a sleeping cell's from its mass moments."""
    if bed.sleep[c] == 1:
        kt, kr, pe = _rigid_energy(c, bed, geom, prm)
        return wt * kt, wt * kr, wt * pe, wt * bed.cell_un[c], wt * bed.cell_ut[c]
    x, v, w = bed.x, bed.v, bed.w
    cell_pos = geom.cell_pos
    m = prm[P_M]
    kt = 0.0
    kr = 0.0
    pe = 0.0
    for i in range(bed.cell_start[c], bed.cell_start[c + 1]):
        kt += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
        kr += w[i, 0] * w[i, 0] + w[i, 1] * w[i, 1] + w[i, 2] * w[i, 2]
        pe += x[i, 2] + cell_pos[c, 2]
    return (wt * 0.5 * m * kt, wt * 0.5 * prm[P_I] * kr, wt * m * prm[P_G] * pe,
            wt * bed.cell_un[c], wt * bed.cell_ut[c])


@njit(cache=True)
def bed_energy(bed, geom, prm, out):
    """Weighted particle energies at the current (synchronous) state.

    ``out`` (5,) is written with the sums over the cells of :func:`_cell_energy` [J].
    """
    for k in range(5):
        out[k] = 0.0
    for c in range(bed.cell_start.shape[0] - 1):
        kt, kr, pe, en, et = _cell_energy(c, bed, geom, prm, geom.weights[c])
        out[0] += kt
        out[1] += kr
        out[2] += pe
        out[3] += en
        out[4] += et


@njit(cache=True)
def bed_kinetic_energy(bed, geom, prm):
    """Weighted translational plus rotational kinetic energy [J]: ``out[0] + out[1]`` of
    :func:`bed_energy`, summed in the same order (bitwise equal)."""
    kt_sum = 0.0
    kr_sum = 0.0
    for c in range(bed.cell_start.shape[0] - 1):
        wt = geom.weights[c]
        if bed.sleep[c] == 1:
            kt, kr, _ = _rigid_energy(c, bed, geom, prm)
            kt_sum += wt * kt
            kr_sum += wt * kr
            continue
        v, w = bed.v, bed.w
        kt = 0.0
        kr = 0.0
        for i in range(bed.cell_start[c], bed.cell_start[c + 1]):
            kt += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
            kr += w[i, 0] * w[i, 0] + w[i, 1] * w[i, 1] + w[i, 2] * w[i, 2]
        kt_sum += wt * 0.5 * prm[P_M] * kt
        kr_sum += wt * 0.5 * prm[P_I] * kr
    return kt_sum + kr_sum


@njit(cache=True)
def _cell_escape(c, bed, worst):
    """The larger of worst and the largest distance [m] by which a particle centre of cell c
    lies outside one of the cell's current wall planes (``planes[c]``); a sleeping cell's
    particles move with its walls."""
    if bed.sleep[c] == 1:
        return worst
    x = bed.x
    planes = bed.planes
    for i in range(bed.cell_start[c], bed.cell_start[c + 1]):
        for k in range(8):
            d = (planes[c, k, 0] * x[i, 0] + planes[c, k, 1] * x[i, 1]
                 + planes[c, k, 2] * x[i, 2] - planes[c, k, 3])
            if d > worst:
                worst = d
    return worst


@njit(cache=True, _nrt=False)
def _shake_cell(c, bed, geom, prm, p_ref, axis, amp, omega, t0, nsteps, every, cell_acc,
                cell_hist, check_escape, cell_worst, u, ud, udd):
    """All ``nsteps`` steps of cell c under the prescribed motion (cells are independent)."""
    dt = prm[P_DT]
    cell_en = bed.cell_en
    for k in range(6):
        u[c, k] = 0.0
        ud[c, k] = 0.0
        udd[c, k] = 0.0
    worst = -np.inf
    for n in range(nsteps):
        t = t0 + (n + 1) * dt
        u[c, axis] = amp * math.sin(omega * t)
        ud[c, axis] = amp * omega * math.cos(omega * t)
        udd[c, axis] = -omega * omega * u[c, axis]
        _cell_step(c, bed, geom, prm, p_ref, u[c], ud[c], udd[c], np.bool_(True))
        for k in range(4):
            cell_acc[c, k] += cell_en[c, k]
        if check_escape:  # planes[c] hold the walls at this step's position
            worst = _cell_escape(c, bed, worst)
        if every > 0 and (n + 1) % every == 0:
            row = (n + 1) // every - 1
            if row < cell_hist.shape[1]:
                for k in range(4):
                    cell_hist[c, row, k] = cell_acc[c, k]
                kt, kr, pe, en, et = _cell_energy(c, bed, geom, prm, 1.0)
                cell_hist[c, row, 4] = kt
                cell_hist[c, row, 5] = kr
                cell_hist[c, row, 6] = pe
                cell_hist[c, row, 7] = en
                cell_hist[c, row, 8] = et
    cell_worst[c] = worst


@njit(cache=True, parallel=True)
def _shake_parallel(bed, geom, prm, p_ref, axis, amp, omega, t0, nsteps, every, cell_acc,
                    cell_hist, check_escape, cell_worst, u, ud, udd):
    for c in prange(cell_acc.shape[0]):
        _shake_cell(np.int64(c), bed, geom, prm, p_ref, axis, amp, omega, t0, nsteps, every, cell_acc,
                    cell_hist, check_escape, cell_worst, u, ud, udd)


@njit(cache=True)
def shake_run(bed, geom, prm, p_ref, axis, amp, omega, t0, nsteps, every, acc, wrench,
              hist, check_escape):
    """Standalone driver: walls moved sinusoidally, u[axis] = amp sin(omega t).

    Advances ``nsteps`` steps from time ``t0`` [s].  The motion is prescribed, so the cells
    are independent: each cell runs all its steps in one parallel task (one parallel
    region per call, not per step).  Every ``every`` steps a row of ``hist``
    ((nsteps // every, 10)) is written: [t, acc[0:4] (cumulative), bed energy (5)].
    Returns the largest distance [m] by which a particle centre lay outside its cell's
    walls (checked every step; negative: the smallest clearance) when ``check_escape``,
    else -inf.  ``acc`` (4,) accumulates (weighted) as in :func:`dem_step`; ``wrench``
    (6,) is written with the final wrench.
    """
    ncell = bed.cell_start.shape[0] - 1
    weights = geom.weights
    dt = prm[P_DT]
    nrow = hist.shape[0]
    cell_acc = np.zeros((ncell, 4))
    cell_hist = np.zeros((ncell, nrow, 9))
    cell_worst = np.full(ncell, -np.inf)
    u = np.zeros((ncell, 6))
    ud = np.zeros((ncell, 6))
    udd = np.zeros((ncell, 6))
    if _parallel(bed, prm):
        _shake_parallel(bed, geom, prm, p_ref, axis, amp, omega, t0, nsteps, every, cell_acc,
                        cell_hist, check_escape, cell_worst, u, ud, udd)
    else:
        for c in range(ncell):
            _shake_cell(c, bed, geom, prm, p_ref, axis, amp, omega, t0, nsteps, every,
                        cell_acc, cell_hist, check_escape, cell_worst, u, ud, udd)
    for row in range(nrow):
        hist[row, 0] = t0 + (row + 1) * every * dt
        for k in range(9):
            hist[row, 1 + k] = 0.0
        for k in range(4):
            hist[row, 1 + k] = acc[k]
        for c in range(ncell):
            for k in range(9):
                hist[row, 1 + k] += weights[c] * cell_hist[c, row, k]
    for c in range(ncell):
        for k in range(4):
            acc[k] += weights[c] * cell_acc[c, k]
    _reduce(bed, geom, p_ref, wrench, acc, np.bool_(False))
    worst = -np.inf
    for c in range(ncell):
        if cell_worst[c] > worst:
            worst = cell_worst[c]
    return worst


def allocate_bed(counts) -> Bed:
    """A zeroed :class:`Bed` for cells holding ``counts`` particles."""
    counts = np.asarray(counts, dtype=np.int64)
    ncell = len(counts)
    n = int(counts.sum())
    cell_start = np.zeros(ncell + 1, dtype=np.int64)
    cell_start[1:] = np.cumsum(counts)
    return Bed(
        x=np.zeros((n, 3)), v=np.zeros((n, 3)), w=np.zeros((n, 3)), f=np.zeros((n, 3)),
        tq=np.zeros((n, 3)), nb=np.full((n, MAX_NB), -1, dtype=np.int32),
        nb_n=np.zeros(n, dtype=np.int32), xi_p=np.zeros((n, MAX_NB, 3)),
        xi_w=np.zeros((n, 8, 3)), x_ref=np.zeros((n, 3)), cell_start=cell_start,
        cell_un=np.zeros(ncell), cell_ut=np.zeros(ncell), acc_p=np.zeros((n, 12)),
        cell_wr=np.zeros((ncell, 6)), cell_en=np.zeros((ncell, 4)),
        planes=np.zeros((ncell, 8, 4)), nb_tmp=np.full((ncell, MAX_NB), -1, dtype=np.int32),
        xi_tmp=np.zeros((ncell, MAX_NB, 3)), status=np.zeros(ncell, dtype=np.int32),
        sleep=np.zeros(ncell, dtype=np.int32), calm=np.zeros(ncell, dtype=np.int64),
        cell_u=np.zeros((ncell, 6)), cell_wall=np.zeros((ncell, 12)), cell_mom=np.zeros((ncell, 11)),
        overlap=np.zeros(ncell),
    )

"""Linear reference: python-control state-space models and FRFs of the reduced model.

Two realisations of the same reduced model (no particles):

- :func:`displacement_system`: the 6 base displacements in, the payload CM's 6 absolute
  displacements out (proper: the base acceleration load is realised per mode as
  -L s^2/(s^2 + 2 zeta Omega s + Omega^2) = -L + L (2 zeta Omega s + Omega^2)/(...)).
- :func:`base_motion_system`: base displacement, velocity and acceleration in (18), the payload
  CM's displacement, velocity and acceleration out (18), states [q, q'] as in the FMU.

and, for the system co-simulation (``mgsp system``), the isolator with the reaction on its
base (:func:`isolator_system`, the FMU's 24 outputs), the shaker table
(:func:`table_system`) and the two-way interconnection of both (:func:`coupled_system`).

Frequencies are in Hz at this interface; responses are complex arrays shaped
(n_out, n_in, n_freq). The same model's direct modal sums, without python-control, are
:func:`mgsp_core.structure.modal.modal_transmissibility` and ``leg_transmissibility``.
"""

from __future__ import annotations

import math

import control
import numpy as np

from mgsp_core.interface import AXES, BASE_INPUTS, PAYLOAD_OUTPUTS, REACTION_OUTPUTS
from mgsp_core.structure.modal import ReducedModel
from mgsp_core.structure.table import TableModes

__all__ = [
    "DRIVE_FORCE",
    "TABLE_MOTION",
    "TABLE_WRENCH",
    "base_motion_system",
    "coupled_system",
    "displacement_system",
    "free_base_transmissibility",
    "frequency_response",
    "isolator_system",
    "table_system",
    "transmissibility",
]

#: the table's interface motion: displacement, velocity, acceleration of each axis (18 names)
TABLE_MOTION = tuple(f"interface_{k}{a}" for k in ("", "v", "a") for a in AXES)
#: the wrench the isolator exerts on the table at the interface point (6 names)
TABLE_WRENCH = ("interface_fx", "interface_fy", "interface_fz", "interface_mx", "interface_my",
                "interface_mz")
#: the shaker's drive force on the table (3 names)
DRIVE_FORCE = ("drive_fx", "drive_fy", "drive_fz")


def displacement_system(rm: ReducedModel) -> control.StateSpace:
    """State-space model: 6 base displacements [m, rad] in, 6 payload CM displacements out."""
    n = rm.n_modes
    om, z = rm.omega_rad_s, rm.damping_ratio
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.diag(om**2)
    a[n:, n:] = -np.diag(2 * z * om)
    b = np.vstack([np.zeros((n, 6)), rm.participation])
    c = rm.phi_top @ np.hstack([np.diag(om**2), np.diag(2 * z * om)])
    d = rm.rigid_top - rm.phi_top @ rm.participation
    return control.ss(a, b, c, d, inputs=[f"base_{ax}" for ax in AXES],
                      outputs=[f"payload_{ax}" for ax in AXES])


def base_motion_system(rm: ReducedModel) -> control.StateSpace:
    """State-space model with states [q, q'] (the FMU's): inputs [x_b, v_b, a_b] (18,),
    outputs [y, y', y''] (18,) of the payload CM; SI units, rad for rotations."""
    n = rm.n_modes
    om2, c2 = np.diag(rm.omega_rad_s**2), np.diag(2 * rm.damping_ratio * rm.omega_rad_s)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-om2, -c2]])
    b = np.zeros((2 * n, 18))
    b[n:, 12:] = -rm.participation
    p, r = rm.phi_top, rm.rigid_top
    c = np.zeros((18, 2 * n))
    d = np.zeros((18, 18))
    c[:6, :n] = p
    c[6:12, n:] = p
    c[12:, :n] = -p @ om2
    c[12:, n:] = -p @ c2
    d[:6, :6] = r
    d[6:12, 6:12] = r
    d[12:, 12:] = r - p @ rm.participation
    names = [f"{k}{ax}" for k in ("", "v", "a") for ax in AXES]
    return control.ss(a, b, c, d, inputs=[f"base_{n_}" for n_ in names],
                      outputs=[f"payload_{n_}" for n_ in names])


def isolator_system(rm: ReducedModel) -> control.StateSpace:
    """The isolator as the FMU at zero fill: inputs the 18 base motions (:data:`BASE_INPUTS`,
    [m, m/s, m/s^2; rad, ...]), outputs the 18 payload CM motions and the reaction on the base
    (6, [N, N m]; :data:`REACTION_OUTPUTS`): R = L^T (2 zeta Omega q' + Omega^2 q) +
    (L^T L - M_rigid) x_b'' (as :func:`mgsp_core.coupled.kernels.outputs` without particles)."""
    n = rm.n_modes
    motion = base_motion_system(rm)
    lt = rm.participation.T
    c = np.vstack([motion.C, np.hstack([lt @ np.diag(rm.omega_rad_s**2),
                                        lt @ np.diag(2 * rm.damping_ratio * rm.omega_rad_s)])])
    d = np.vstack([motion.D, np.zeros((6, 18))])
    d[18:, 12:] = lt @ rm.participation - rm.reaction_base
    assert c.shape == (24, 2 * n)
    return control.ss(motion.A, motion.B, c, d, inputs=[n_ for names in BASE_INPUTS for n_ in names],
                      outputs=list(PAYLOAD_OUTPUTS + REACTION_OUTPUTS))


def table_system(tm: TableModes) -> control.StateSpace:
    """The shaker table: inputs the isolator's wrench on it (6, [N, N m]; :data:`TABLE_WRENCH`)
    and the drive force (3, [N]; :data:`DRIVE_FORCE`), outputs the interface motion (18,
    [m, m/s, m/s^2; rad, ...]; :data:`TABLE_MOTION`); states [q, q']."""
    n = tm.n_modes
    om2, c2 = np.diag(tm.omega_rad_s**2), np.diag(2 * tm.damping_ratio * tm.omega_rad_s)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-om2, -c2]])
    g = np.hstack([tm.phi_interface.T, tm.phi_drive.T])  # (n, 9) modal force per input
    b = np.vstack([np.zeros((n, 9)), g])
    p = tm.phi_interface
    c = np.block([[p, np.zeros((6, n))], [np.zeros((6, n)), p], [-p @ om2, -p @ c2]])
    d = np.zeros((18, 9))
    d[12:] = p @ g
    return control.ss(a, b, c, d, inputs=list(TABLE_WRENCH + DRIVE_FORCE), outputs=list(TABLE_MOTION))


def coupled_system(rm: ReducedModel, tm: TableModes) -> control.StateSpace:
    """The two-way interconnection of :func:`table_system` and :func:`isolator_system`: the
    table's interface motion drives the isolator's base, the isolator's reaction acts on the
    table. Inputs the drive force (3, [N]), outputs the payload's 18 motions, the reaction (6)
    and the table's 18 interface motions."""
    iso, tab = isolator_system(rm), table_system(tm)
    both = control.append(iso, tab)  # inputs [18 base motions, 6 wrench, 3 drive], outputs [24, 18]
    q = np.zeros((27, 42))
    q[:18, 24:] = np.eye(18)  # the isolator's base motion is the table's interface motion
    q[18:24, 18:24] = np.eye(6)  # the table carries the isolator's reaction
    loop = control.feedback(both, q, sign=+1)
    return control.ss(loop.A, loop.B[:, 24:], loop.C, loop.D[:, 24:], inputs=list(DRIVE_FORCE),
                      outputs=list(PAYLOAD_OUTPUTS + REACTION_OUTPUTS + TABLE_MOTION))


def free_base_transmissibility(rm: ReducedModel, f_hz: np.ndarray, free: tuple) -> np.ndarray:
    """Payload CM response per unit base displacement (6, 6, n_f) with the base axes `free`
    (indices into :data:`AXES`) left free instead of held: a massless base that the isolator's
    reaction cannot push along them (its force or moment there is zero), as the paper's test
    left the base's Z translation free for its thetaX input. Columns of free axes are nan."""
    free = list(free)
    held = [k for k in range(6) if k not in free]
    g = _per_base_displacement(frequency_response(isolator_system(rm), f_hz), f_hz)  # (24, 6, n_f)
    payload, reaction = g[:6], g[18:24]
    out = np.full((6, 6, g.shape[-1]), np.nan + 0j)
    for k in range(g.shape[-1]):
        # the free axes move so that the reaction along them vanishes: R_ff x_f = -R_fh x_h
        x_f = -np.linalg.solve(reaction[np.ix_(free, free, [k])][..., 0], reaction[np.ix_(free, held, [k])][..., 0])
        out[:, held, k] = payload[:, held, k] + payload[:, free, k] @ x_f
    return out


def frequency_response(sys: control.StateSpace, f_hz: np.ndarray) -> np.ndarray:
    """Complex frequency response (n_out, n_in, n_f) of a state-space model at f_hz [Hz]."""
    resp = control.frequency_response(sys, 2.0 * math.pi * np.asarray(f_hz, float), squeeze=False)
    return np.asarray(resp.complex)


def transmissibility(rm: ReducedModel, f_hz: np.ndarray, quantity: str = "displacement") -> np.ndarray:
    """Payload CM response per unit base displacement (6, 6, n_f), from the state-space model:
    ``displacement`` [m/m, rad/rad], ``velocity`` [1/s], or ``acceleration`` [1/s^2]."""
    order = {"displacement": 0, "velocity": 1, "acceleration": 2}
    if quantity not in order:
        raise ValueError(f"quantity = {quantity!r}: must be one of {sorted(order)}")
    k = 6 * order[quantity]
    return _per_base_displacement(frequency_response(base_motion_system(rm), f_hz)[k:k + 6], f_hz)


def _per_base_displacement(h: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
    """The response (n_out, 18, n_f) to the base's displacement, velocity and acceleration
    inputs folded into the response per unit base displacement (n_out, 6, n_f) of a sine:
    the velocity and acceleration columns times j w and (j w)^2."""
    jw = 2j * math.pi * np.asarray(f_hz, float)
    return h[:, 0:6] + jw * h[:, 6:12] + jw**2 * h[:, 12:18]

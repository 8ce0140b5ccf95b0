"""The coupled simulator without particles: against the linear reference, ledger, state."""

import math

import control
import numpy as np
import pytest
from conftest import assert_close, fit, tapered_sine

from mgsp_core.coupled.simulator import CoupledSimulator, StepRefused
from mgsp_core.structure.linear import displacement_system


def run(sim, h, x, v, a, axis, out_index):
    """Payload output `out_index` (< 6) after each of x.size - 1 steps of h on one base axis."""
    return sim.drive_axis(h, axis, np.vstack([x[:-1], v[:-1], a[:-1]]))[out_index]


def test_driving_one_axis_equals_stepping(sim0):
    """drive_axis is the step loop with the other axes at rest, bit for bit."""
    t, x, v, a = tapered_sine(30.0, 1e-4, 0.05, 1e-4, t_ramp=0.02)
    by_axis = CoupledSimulator(sim0.design, sim0.rm).drive_axis(1e-4, 3, np.vstack([x, v, a]))
    sim = CoupledSimulator(sim0.design, sim0.rm)
    inp = np.zeros((3, 6))
    by_step = np.empty_like(by_axis)
    for k in range(t.size):
        inp[:, 3] = x[k], v[k], a[k]
        by_step[:, k] = sim.step(1e-4, inp)[:6]
    assert np.abs(by_step[3]).max() > 0.0
    np.testing.assert_array_equal(by_axis, by_step)


@pytest.fixture(scope="module")
def sim0(design, reduced):
    return CoupledSimulator(design, reduced)


@pytest.mark.parametrize("f_hz,h", [(10.0, 1e-4), (30.4, 1e-4), (100.0, 2e-5)])
def test_zero_fill_equals_linear_reference(design, reduced, f_hz, h):
    """Same tapered sine into both; amplitude and phase of the response fitted over the
    same window (below, at and above the suspension modes)."""
    t, x, v, a = tapered_sine(f_hz, 1e-4, 3.0, h)
    y = run(CoupledSimulator(design, reduced), h, x, v, a, axis=2, out_index=2)
    u = np.zeros((6, t.size))
    u[2] = x
    y_ref = control.forced_response(displacement_system(reduced), t, u).outputs[2][1:]
    window = (t[1:] > 1.0) & (t[1:] < 2.5)
    amp, ph = fit(t[1:][window], y[window], f_hz)
    amp_ref, ph_ref = fit(t[1:][window], y_ref[window], f_hz)
    assert amp == pytest.approx(amp_ref, rel=5e-3), f"amplitude at {f_hz} Hz"
    assert math.degrees(abs(ph - ph_ref)) < 0.5, f"phase at {f_hz} Hz"


def test_zero_input_gives_zero_output(sim0):
    sim = CoupledSimulator(sim0.design, sim0.rm)
    for _ in range(100):
        out = sim.step(1e-4, np.zeros((3, 6)))
    assert np.all(out == 0.0)


def test_energy_ledger_closes(design, reduced):
    sim = CoupledSimulator(design, reduced)
    t, x, v, a = tapered_sine(45.0, 1e-4, 0.6, 1e-4, t_ramp=0.1)
    run(sim, 1e-4, x, v, a, axis=0, out_index=0)
    led = sim.energy_ledger()
    assert led["work_base_j"] > 0 and led["structural_dissipation_j"] > 0
    assert abs(led["residual_relative"]) < 1e-3, led


def test_static_base_tilt_moves_payload_rigidly(design, reduced):
    """A base rotation held still: the payload CM follows as a rigid body (low-frequency limit)."""
    sim = CoupledSimulator(design, reduced)
    inp = np.zeros((3, 6))
    inp[0, 3] = 1e-4  # rx [rad], no velocity or acceleration
    out = sim.step(1e-3, inp)
    z_cm = reduced.ref_m[2]
    # the base starts tilted: the top follows rigidly, y = -z rx
    assert out[3] == pytest.approx(1e-4, rel=1e-9)
    assert out[1] == pytest.approx(-z_cm * 1e-4, rel=1e-9)


def test_state_restore_is_bitwise(design, reduced):
    sim = CoupledSimulator(design, reduced)
    t, x, v, a = tapered_sine(30.0, 1e-4, 0.2, 1e-4, t_ramp=0.05)
    half = x.size // 2
    run(sim, 1e-4, x[:half + 1], v[:half + 1], a[:half + 1], 2, 2)
    saved = sim.get_state()
    y1 = run(sim, 1e-4, x[half:], v[half:], a[half:], 2, 2)
    sim.set_state(saved)
    y2 = run(sim, 1e-4, x[half:], v[half:], a[half:], 2, 2)
    assert np.array_equal(y1, y2)


@pytest.mark.parametrize("row,col,value", [(0, 0, math.nan), (2, 5, math.inf)])
def test_non_finite_input_refused_without_change(sim0, row, col, value):
    before = sim0.get_state()
    inp = np.zeros((3, 6))
    inp[row, col] = value
    name = f"base_{['', 'v', 'a'][row]}{['x', 'y', 'z', 'rx', 'ry', 'rz'][col]} = {value!r}"
    with pytest.raises(StepRefused, match=name):
        sim0.step(1e-4, inp)
    after = sim0.get_state()
    assert all(np.array_equal(before[k], after[k]) for k in before)


def test_bad_step_size(sim0):
    with pytest.raises(StepRefused, match="step size"):
        sim0.step(0.0, np.zeros((3, 6)))


def test_step_wall_speed_kernel_equals_its_matrix_form(reduced):
    """The step guard's wall-speed kernel is the reduced model's matrix form (to round-off: its
    sums run in another order than BLAS's)."""
    from mgsp_core.coupled import kernels as ck

    rng = np.random.default_rng(3)
    qd, inp = 1e-3 * rng.standard_normal(reduced.n_modes), rng.standard_normal((3, 6))
    phi, rig = np.ascontiguousarray(reduced.phi_top), np.ascontiguousarray(reduced.rigid_top)
    h, reach = 1e-4, 0.07  # [s, m]
    v_top = rig @ (np.abs(inp[1]) + np.abs(inp[2]) * h) + np.abs(phi @ qd)
    speed = ck.step_wall_speed(phi, rig, qd, inp, h, reach, np.empty(6))
    assert speed == pytest.approx(np.linalg.norm(v_top[:3]) + np.linalg.norm(v_top[3:]) * reach, rel=1e-12)


def test_leg_response_is_the_reduced_models_leg_maps(design, reduced):
    """The kernel's strokes and largest hinge bending are the maps' products, to rounding."""
    sim = CoupledSimulator(design, reduced)
    rng = np.random.default_rng(3)
    sim.q[:] = 1e-6 * rng.normal(size=sim.q.size)
    sim.base[0] = 1e-5 * rng.normal(size=6)
    stroke, hinge = sim.leg_response()
    dq, xb = sim.q - sim.q_eq, sim.base[0]
    np.testing.assert_allclose(stroke, reduced.stroke_modal @ dq + reduced.stroke_rigid @ xb, rtol=1e-12,
                               atol=1e-12 * np.abs(stroke).max())
    bend = reduced.hinge_modal @ dq + reduced.hinge_rigid @ xb
    assert hinge == pytest.approx(np.sqrt((bend * bend).sum(axis=1)).max(), rel=1e-12)


def test_leg_response_equals_the_linear_model(design):
    """The simulator's bellows strokes and largest hinge bending under a steady 30 Hz X sine
    (zeta = 0.05 to settle) equal the linear model's, leg_transmissibility x amplitude (1 %)."""
    import dataclasses

    from mgsp_core.structure.modal import leg_transmissibility, reduced_model

    damped = dataclasses.replace(design, structure=dataclasses.replace(design.structure, damping_ratio=0.05))
    rm = reduced_model(damped)
    sim = CoupledSimulator(damped, rm)
    f, h, amp = 30.0, 1e-4, 1e-4
    t, x, v, a = tapered_sine(f, amp, 1.2, h, t_ramp=0.2)
    inp = np.zeros((3, 6))
    strokes, hinge = np.empty((x.size - 1, 6)), np.empty(x.size - 1)
    for k in range(x.size - 1):
        inp[:, 0] = x[k], v[k], a[k]
        sim.step(h, inp)
        strokes[k], hinge[k] = sim.leg_response()
    window = (t[1:] > 0.6) & (t[1:] < 1.0)
    stroke_ref, hinge_ref = leg_transmissibility(rm, [f])
    for leg in range(6):
        got, _ = fit(t[1:][window], strokes[window, leg], f)
        assert got == pytest.approx(amp * abs(stroke_ref[leg, 0, 0]), rel=1e-2), f"stroke of leg {leg}"
    # the largest hinge rotation's peak over a cycle, against the largest of the linear amplitudes
    # (each hinge's rotation vector is elliptical: its peak is at least its largest component's)
    peak = hinge[window].max()
    components = amp * np.abs(hinge_ref[:, :, 0, 0])
    assert components.max() <= peak * (1 + 1e-2)
    assert peak <= np.sqrt((components**2).sum(axis=1)).max() * (1 + 1e-2)


def test_base_derivatives_are_the_quadratics_through_the_last_three_accelerations():
    """Jerk and snap of the base extrapolation: exact for an acceleration quadratic in time,
    over unequal steps; the line through two steps on the second step, nothing on the first."""
    from mgsp_core.coupled.kernels import base_derivatives

    rng = np.random.default_rng(3)
    c0, c1, c2 = rng.normal(size=(3, 6))
    t0, h1, h2 = 0.37, 2e-5, 7e-5
    acc = lambda t: c0 + c1 * t + c2 * t * t  # noqa: E731
    base = np.zeros((5, 6))
    base[2], base[3], base[4] = acc(t0), acc(t0 - h1), acc(t0 - h1 - h2)
    jerk, snap = np.empty(6), np.empty(6)
    base_derivatives(base, np.array([t0, h1, h2]), jerk, snap)
    assert_close(jerk, c1 + 2.0 * c2 * t0, rtol=1e-6, quantity="jerk of a quadratic")
    assert_close(snap, 2.0 * c2, rtol=1e-5, quantity="snap of a quadratic")
    base_derivatives(base, np.array([t0, h1, 0.0]), jerk, snap)
    np.testing.assert_array_equal(jerk, (base[2] - base[3]) / h1)
    assert np.all(snap == 0.0)
    base_derivatives(base, np.zeros(3), jerk, snap)
    assert np.all(jerk == 0.0) and np.all(snap == 0.0)


def test_base_extrapolation_error_is_third_order_in_the_step(design, reduced):
    """Z at 300 Hz, zero fill, where |H| is about 0.009 and the extrapolation's error shows
    most: the direct |H| at f h = 1.2e-2 and 6e-3 against f h = 1e-3 (docs/studies/step-size.md).
    Halving the step divides the error by about 8 (by 4 for the line the kernel used before
    2026-12-24), and at f h = 6e-3 (STEP_FH) it stays within 0.5 %."""
    from harness.excitation import ContinuousSine
    from harness.frf import fundamental

    f = 300.0

    def h_direct(fh):
        h = fh / f
        block = ContinuousSine(f, h, 1e-5, "displacement", 0.05).dwell(0.25)
        y = CoupledSimulator(design, reduced).drive_axis(
            h, 2, np.vstack([block.displacement, block.velocity, block.acceleration]))[2]
        w = block.time >= 0.15
        return fundamental(block.time[w] + h, y[w], f)[0] / fundamental(block.time[w], block.displacement[w], f)[0]

    ref = h_direct(1e-3)
    coarse, fine = (abs(h_direct(fh) / ref - 1.0) for fh in (1.2e-2, 6e-3))
    assert 6.0 < coarse / fine < 10.0, f"error ratio {coarse / fine:.3g} for a halved step"
    assert fine < 5e-3, f"|H| error {fine:.3g} at f h = 6e-3"

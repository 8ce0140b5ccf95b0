"""Tests of harness.stepped: the stepped sine that dwells until steady, on discrete linear
systems whose frequency response is known exactly."""

import numpy as np
import pytest
from scipy import signal

from harness.frf import stepped_sine_frf
from harness.stepped import DwellRule, measure_stepped, window_statistics

DT = 1e-4
F_N, ZETA = 30.0, 0.02


def sdof_system():
    """Base-excited SDOF, absolute displacement over base displacement
    (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2), discretised (bilinear) at DT."""
    w = 2 * np.pi * F_N
    a = np.array([[0.0, 1.0], [-w**2, -2 * ZETA * w]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[w**2, 2 * ZETA * w]])
    return signal.cont2discrete((a, b, c, np.zeros((1, 1))), DT, method="bilinear")[:4]


def advancer(system, noise=0.0, seed=0):
    """``advance(u) -> y`` of a discrete system as a co-simulation slave: the output at
    t_{k+1} is the system's output at sample k (a one-sample delay), plus optional white noise."""
    a, b, c, d = system
    state = np.zeros(a.shape[0])
    rng = np.random.default_rng(seed)

    def advance(u):
        nonlocal state
        y = np.empty((1, u.shape[1]))
        for k, x in enumerate(u[0]):
            y[0, k] = (c @ state)[0] + d[0, 0] * x
            state = a @ state + b[:, 0] * x
        return y + noise * rng.standard_normal(y.shape)

    return advance


def exact_response(system, f):
    """z^-1 H_d(z) at z = exp(j 2 pi f DT): the delayed discrete FRF."""
    a, b, c, d = system
    z = np.exp(2j * np.pi * np.asarray(f) * DT)
    h = np.array([(c @ np.linalg.solve(zk * np.eye(a.shape[0]) - a, b) + d)[0, 0] for zk in z])
    return h / z


STEPS = np.array([10.0, 26.0, 29.0, 30.0, 30.5, 31.0, 34.0, 60.0])


def run(rule, noise=0.0):
    system = sdof_system()
    rec = measure_stepped(advancer(system, noise), [0.0], STEPS, DT, 1e-4, rule, [0])
    est = stepped_sine_frf(rec.excitation.time, rec.excitation.displacement, rec.outputs,
                           rec.step_frequency, rec.measure_slices)
    return rec, est.H[0] / exact_response(system, STEPS) - 1.0


def rule(tolerance, settle_s=0.1, max_dwell_s=4.0):
    settle = np.maximum(np.ceil(settle_s * STEPS).astype(int), 3)
    measure = np.maximum(np.ceil(0.1 * STEPS).astype(int), 3)
    return DwellRule(settle, measure, tolerance, max_dwell_s, 0.05, 2)


def test_dwelling_until_steady_gives_the_steady_state_where_a_fixed_dwell_does_not():
    """zeta = 0.02: a transient decays in about 1/(zeta w) = 0.27 s. A fixed 0.1 s settle
    and one 0.1 s window miss the steady state near the resonance by several per cent; the
    rule (tolerance 0.5 %) dwells there until it is reached."""
    fixed, err_fixed = run(rule(0.0))
    assert (fixed.windows == 1).all() and fixed.settled.all()
    assert np.abs(err_fixed).max() > 0.03, "a 0.2 s dwell is not steady at zeta = 0.02"
    adaptive, err = run(rule(0.005))
    assert adaptive.settled.all(), f"steps not settled: {STEPS[~adaptive.settled]}"
    assert np.abs(err).max() < 0.01, f"relative error of H per step: {np.round(err, 4)}"
    near = np.abs(STEPS - F_N) <= 1.0
    assert adaptive.windows[near].min() > adaptive.windows[~near].min(), \
        "the steps at the resonance need the longest dwell"
    assert (adaptive.uncertainty[adaptive.settled] <= 0.005).all()


def test_noise_is_averaged_and_reported():
    """White output noise of 5 % of the base amplitude: a step dwells until the standard error
    of its estimate is below the tolerance, and the error stays within a few of them."""
    rec, err = run(rule(0.01), noise=5e-6)
    quiet, _ = run(rule(0.01))
    assert rec.settled.all()
    assert rec.windows.sum() > quiet.windows.sum(), "noise makes the steps dwell longer"
    assert np.all(np.abs(err) <= 4 * np.maximum(rec.uncertainty, 0.0025)), \
        f"error {np.round(err, 4)} against the reported uncertainty {np.round(rec.uncertainty, 4)}"


def test_longest_dwell_ends_an_unsettled_step():
    rec, _ = run(rule(1e-6, max_dwell_s=0.6), noise=5e-6)
    assert not rec.settled.any(), "a tolerance of 1e-6 cannot be met through noise in 0.6 s"
    assert (rec.windows >= 4).all(), "at least four windows per step"
    too_long = rec.dwell_s > 0.6 + 1e-9
    assert (rec.windows[too_long] == 4).all(), "only the four-window minimum may exceed the limit"


def test_same_system_and_rule_give_the_same_record_bitwise():
    a, _ = run(rule(0.01), noise=5e-6)
    b, _ = run(rule(0.01), noise=5e-6)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    np.testing.assert_array_equal(a.measure_slices, b.measure_slices)


def test_window_statistics():
    h = np.array([[1.0 + 0j], [3.0], [2.0], [2.0], [2.0], [2.0]])
    first, uncertainty, drift = window_statistics(h)
    assert first == 3
    assert uncertainty == 0.0, "identical windows in the second half"
    assert drift == pytest.approx(0.0), "the halves' means are both 2"
    first, uncertainty, drift = window_statistics(np.array([[1.0], [1.0], [2.0], [4.0]]))
    assert drift == pytest.approx(abs(1.0 - 3.0) / 3.0)
    assert uncertainty == pytest.approx(np.std([2.0, 4.0], ddof=1) / np.sqrt(2) / 3.0)
    _, uncertainty, drift = window_statistics(np.array([[1.0]]))
    assert np.isnan(uncertainty) and np.isnan(drift)


@pytest.mark.parametrize("change, pattern", [
    (dict(tolerance=-0.1), r"DwellRule.tolerance must be in \[0, 1\), got -0.1"),
    (dict(max_dwell_s=0.0), r"DwellRule.max_dwell_s must be a finite number > 0 s, got 0.0"),
    (dict(measure_cycles=np.array([3])), r"DwellRule.measure_cycles must be 8 integers"),
    (dict(ramp_cycles=99), r"DwellRule.ramp_cycles must be an integer in \[0, settle_cycles\[0\]"),
])
def test_bad_rule_is_refused_with_the_field_named(change, pattern):
    import dataclasses

    with pytest.raises(ValueError, match=pattern):
        measure_stepped(advancer(sdof_system()), [0.0], STEPS, DT, 1e-4,
                        dataclasses.replace(rule(0.01), **change), [0])

"""Tests of harness.stepped: the stepped sine's one schedule, as a fixed-dwell signal made
beforehand and as a dwell until steady on discrete linear systems whose frequency response
is known exactly."""

import dataclasses

import numpy as np
import pytest
from conftest import assert_close, central_difference, second_difference
from scipy import signal

from harness.frf import stepped_sine_frf
from harness.stepped import (
    DwellRule,
    PeakRefinement,
    measure_stepped,
    refined_frequencies,
    stepped_sine,
    window_statistics,
)
from mgsp_core.validation import InputError

DT = 1e-4
F_N, ZETA = 30.0, 0.02


def sdof_system(zeta=ZETA):
    """Base-excited SDOF, absolute displacement over base displacement
    (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2), discretised (bilinear) at DT."""
    w = 2 * np.pi * F_N
    a = np.array([[0.0, 1.0], [-w**2, -2 * zeta * w]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[w**2, 2 * zeta * w]])
    return signal.cont2discrete((a, b, c, np.zeros((1, 1))), DT, method="bilinear")[:4]


def advancer(system, noise=0.0, seed=0):
    """``advance(u, h) -> y`` of a discrete system (of one sample interval, `h` unused) as a
    co-simulation slave: the output at t_{k+1} is the system's output at sample k (a
    one-sample delay), plus optional white noise."""
    a, b, c, d = system
    state = np.zeros(a.shape[0])
    rng = np.random.default_rng(seed)

    def advance(u, _h):
        nonlocal state
        y = np.empty((1, u.shape[1]))
        for k, x in enumerate(u[0]):
            y[0, k] = (c @ state)[0] + d[0, 0] * x
            state = a @ state + b[:, 0] * x
        return y + noise * rng.standard_normal(y.shape)

    return advance


def exact_response(system, f, dt=DT):
    """z^-1 H_d(z) at z = exp(j 2 pi f dt): the delayed discrete FRF of `system` (sampled
    every `dt` [s])."""
    a, b, c, d = system
    z = np.exp(2j * np.pi * np.asarray(f) * dt)
    h = np.array([(c @ np.linalg.solve(zk * np.eye(a.shape[0]) - a, b) + d)[0, 0] for zk in z])
    return h / z


STEPS = np.array([10.0, 26.0, 29.0, 30.0, 30.5, 31.0, 34.0, 60.0])


def run(rule, noise=0.0, zeta=ZETA, steps=STEPS):
    system = sdof_system(zeta)
    rec = measure_stepped(advancer(system, noise), [0.0], steps, DT, 1e-4, rule, [0])
    est = stepped_sine_frf(rec.excitation.time, rec.excitation.displacement, rec.outputs,
                           rec.step_frequency, rec.measure_slices, rec.lines_hz)
    return rec, est.H[0] / exact_response(system, rec.step_frequency) - 1.0


def rule(tolerance, settle_s=0.1, max_dwell_s=4.0, steps=STEPS):
    settle = np.maximum(np.ceil(settle_s * steps).astype(int), 3)
    measure = np.maximum(np.ceil(0.1 * steps).astype(int), 3)
    return DwellRule(settle, measure, 0.05, 2, tolerance=tolerance, max_dwell_s=max_dwell_s)


def fixed(n_steps, settle_cycles, measure_cycles, ramp_cycles, transition_s=0.05):
    """A fixed-dwell rule with the same cycle counts at every step."""
    return DwellRule(np.full(n_steps, settle_cycles), np.full(n_steps, measure_cycles), transition_s,
                     ramp_cycles)


# ---------------------------------------------------------------- the fixed-dwell signal


def test_stepped_sine_steps_and_measure_windows():
    freqs, dt, acc, tr = np.array([5.0, 12.5, 40.0]), 1e-4, 2.0, 0.03
    s = stepped_sine(freqs, dt, acc, fixed(3, 6, 10, 3, transition_s=tr), amplitude_kind="acceleration")
    e = s.excitation
    assert_close(s.step_frequency, freqs, quantity="step frequencies")
    dwell_start = 0.0
    for k, f in enumerate(freqs):
        start, stop = s.measure_slices[k]
        t = e.time[start:stop]
        assert t[0] == pytest.approx(dwell_start + 6 / f, abs=dt), f"window {k} start [s]"
        assert (stop - start) * dt * f == pytest.approx(10, abs=2 * dt * f), \
            f"measure window length of step {k} [cycles]"
        assert_close(e.frequency[start:stop], f, quantity=f"frequency of step {k}")
        # Steady part: a sine of constant amplitude at f (phase carried over from before).
        omega, amp = 2 * np.pi * f, acc / (2 * np.pi * f) ** 2
        x, v, a = (getattr(e, n)[start:stop] for n in ("displacement", "velocity", "acceleration"))
        assert_close(np.hypot(x, v / omega), amp, rtol=1e-12, quantity=f"amplitude in window {k}")
        assert_close(a, -omega**2 * x, atol=1e-12 * acc, quantity=f"acceleration in window {k}")
        dwell_start += 16 / f + tr
    assert s.measure_slices[-1, 1] == e.time.size, "the record ends with the last window"


def test_stepped_sine_derivatives_through_transitions_and_start_at_rest():
    dt = 1e-5
    s = stepped_sine([10.0, 20.0, 13.0], dt, 1e-3, fixed(3, 3, 2, 2, transition_s=0.04))
    e = s.excitation
    assert_close(second_difference(e.displacement, dt), e.acceleration[1:-1],
                 atol=1e-5 * np.abs(e.acceleration).max(), quantity="stepped sine acceleration")
    assert_close(central_difference(e.displacement, dt), e.velocity[1:-1],
                 atol=1e-5 * np.abs(e.velocity).max(), quantity="stepped sine velocity")
    assert_close(central_difference(e.velocity, dt), e.acceleration[1:-1],
                 atol=1e-5 * np.abs(e.acceleration).max(), quantity="stepped sine jerk-free")
    for name in ("displacement", "velocity", "acceleration"):
        assert getattr(e, name)[0] == 0.0, f"{name} at t = 0"
    assert np.all(np.abs(np.diff(e.frequency)) < 20.0 * dt / 0.04 * 2), \
        "the frequency changes smoothly (no jump between steps)"


def test_stepped_sine_per_step_cycles():
    """Cycle counts per step: each step's measure window starts after its own settle cycles
    and holds its own measure cycles."""
    dt, freqs = 1e-4, np.array([10.0, 50.0])
    s = stepped_sine(freqs, dt, 1e-3, DwellRule(np.array([4, 20]), np.array([2, 10]), 0.05, 1))
    for k, (f, settle, measure) in enumerate(zip(freqs, (4, 20), (2, 10))):
        start, stop = s.measure_slices[k]
        t_step = s.excitation.time[s.excitation.frequency == f][0]
        assert abs(s.excitation.time[start] - t_step - settle / f) <= dt
        assert abs((stop - start) * dt - measure / f) <= 1.5 * dt


def test_a_fixed_dwell_run_plays_the_signal_made_beforehand():
    """One schedule: measure_stepped with a tolerance of 0 plays stepped_sine's signal, bit for
    bit, measures the same windows, one per step, and dwells settle + measure cycles."""
    fixed_rule = rule(0.0)
    rec = measure_stepped(advancer(sdof_system()), [0.0], STEPS, DT, 1e-4, fixed_rule, [0])
    signal_ = stepped_sine(STEPS, DT, 1e-4, fixed_rule)
    for name in ("time", "displacement", "velocity", "acceleration", "frequency"):
        np.testing.assert_array_equal(getattr(rec.excitation, name), getattr(signal_.excitation, name),
                                      err_msg=name)
    np.testing.assert_array_equal(rec.measure_slices, signal_.measure_slices)
    np.testing.assert_array_equal(rec.step_frequency, signal_.step_frequency)
    assert (rec.windows == 1).all() and rec.settled.all()
    assert np.isnan(rec.uncertainty).all() and np.isnan(rec.drift).all()
    assert_close(rec.dwell_s, (fixed_rule.settle_cycles + fixed_rule.measure_cycles) / STEPS, rtol=1e-12,
                 quantity="dwell of a fixed step")


# ---------------------------------------------------------------- dwelling until steady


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


def test_a_downward_run_reaches_the_same_steady_state_on_a_linear_system():
    """The steps run from the highest down: a linear system's steady state does not depend on
    the path, so every step settles within the tolerance of the exact value as upward; the
    record comes back in ascending frequency, and the first step run (the highest, from rest)
    is the one whose record starts at t = 0."""
    down = STEPS[::-1]
    rec, err = run(rule(0.005, steps=down), steps=down)
    np.testing.assert_array_equal(rec.step_frequency, STEPS)
    assert rec.settled.all() and np.abs(err).max() < 0.01, f"relative error of H per step: {np.round(err, 4)}"
    assert np.argmin(rec.measure_slices[:, 0]) == STEPS.size - 1, "the highest step is run first"
    up, _ = run(rule(0.005))
    assert not np.array_equal(rec.windows, up.windows), "the other path dwells otherwise"


def test_a_sample_interval_per_step_gives_each_step_its_own_steady_state():
    """`dt` as a function of the step frequency (2e-4 s below 30 Hz, 1e-4 s from it on) on a
    system discretised at each interval it is called with (zero-order hold: its state is the
    continuous one at every sample, so a change of interval continues the same motion): each
    step is sampled at its own interval from its start, its glide at that of its higher end,
    and settles within the tolerance of its own interval's exact response."""
    w = 2 * np.pi * F_N
    continuous = (np.array([[0.0, 1.0], [-w**2, -2 * ZETA * w]]), np.array([[0.0], [1.0]]),
                  np.array([[w**2, 2 * ZETA * w]]), np.zeros((1, 1)))
    systems, calls, state = {}, [], np.zeros(2)

    def advance(u, h):
        nonlocal state
        a, b, c, d = systems.setdefault(h, signal.cont2discrete(continuous, h, method="zoh")[:4])
        calls.append((u.shape[1], h))
        y = np.empty((1, u.shape[1]))
        for k, x in enumerate(u[0]):
            y[0, k] = (c @ state)[0] + d[0, 0] * x
            state = a @ state + b[:, 0] * x
        return y

    def interval(f):
        return 2e-4 if f < 30.0 else 1e-4

    rec = measure_stepped(advance, [0.0], STEPS, interval, 1e-4, rule(0.005), [0])
    expected = np.array([interval(f) for f in rec.step_frequency])
    np.testing.assert_array_equal(rec.interval_s, expected)
    t = rec.excitation.time
    for (start, stop), h in zip(rec.measure_slices, expected):
        assert_close(np.diff(t[start:stop]), h, atol=1e-12, quantity="sample interval in a step")
    assert {h for _, h in calls} == {1e-4, 2e-4}
    assert sum(m for m, _ in calls) == t.size, "every sample advanced once, at its block's interval"
    # the glide from 29 to 30 Hz runs at 1e-4 s: the samples before the 30 Hz step's own are
    # 1e-4 s apart back to the end of the 29 Hz step's windows
    k29, k30 = (list(rec.step_frequency).index(f) for f in (29.0, 30.0))
    glide = t[rec.measure_slices[k29, 1]:rec.measure_slices[k30, 0]]
    assert_close(np.diff(glide), 1e-4, atol=1e-12, quantity="glide into 30 Hz and its settle dwell")
    est = stepped_sine_frf(t, rec.excitation.displacement, rec.outputs, rec.step_frequency,
                           rec.measure_slices, rec.lines_hz)
    exact = np.array([exact_response(systems[h], [f], h)[0] for f, h in zip(rec.step_frequency, expected)])
    err = est.H[0] / exact - 1.0
    assert rec.settled.all() and np.abs(err).max() < 0.01, f"relative error of H per step: {np.round(err, 4)}"


def test_noise_is_averaged_and_reported():
    """White output noise of 10 % of the base amplitude: a step dwells until the standard error
    of its estimate is below the tolerance, and the error stays within a few of them."""
    rec, err = run(rule(0.01), noise=1e-5)
    quiet, _ = run(rule(0.01))
    assert rec.settled.all()
    assert rec.windows.sum() > quiet.windows.sum(), "noise makes the steps dwell longer"
    assert np.all(np.abs(err) <= 4 * np.maximum(rec.uncertainty, 0.0025)), \
        f"error {np.round(err, 4)} against the reported uncertainty {np.round(rec.uncertainty, 4)}"


def test_off_resonance_steps_fit_the_ringing_mode_and_end_at_the_least_dwell():
    """zeta = 1/600 (the structure's): each glide leaves the 30 Hz mode ringing for seconds
    (decay time 3.2 s; after the resonant step, at 800 times the 70 Hz step's fundamental).
    Off resonance the rule fits that line beside the fundamental, so the steps after a glide
    end after the least four windows, within the tolerance of the exact steady state; the step
    at the resonance, whose line cannot be told apart, fits none and dwells on. (The first
    step starts from rest: nothing rings.)"""
    steps = np.array([12.0, 45.0, 30.0, 70.0, 110.0])
    rec, err = run(rule(0.02, steps=steps), zeta=1 / 600, steps=steps)
    off = (np.abs(rec.step_frequency - F_N) > 5.0) & (rec.step_frequency != steps[0])
    assert_close(rec.window_lines_hz[off, 0], F_N, atol=0.1, quantity="fitted line [Hz]")
    assert_close(rec.lines_hz[off, 0], F_N, atol=0.1, quantity="line fitted in the estimate [Hz]")
    assert (rec.windows[off] == 4).all() and rec.settled[off].all(), f"windows {rec.windows}"
    assert np.abs(err[off]).max() < 0.02, f"relative error of H per step: {np.round(err, 4)}"
    resonant = rec.step_frequency == F_N
    assert np.isnan(rec.window_lines_hz[resonant]).all() and rec.windows[resonant].min() > 4, \
        "the resonant step dwells until its transient has decayed"


def two_mode_system(f1, f2, zeta):
    """The mean of two base-excited SDOF responses (modes at `f1` and `f2` [Hz], damping
    `zeta`), discretised (bilinear) at DT: two lightly damped modes a few Hz apart, as the
    suspension's."""
    blocks = []
    for f in (f1, f2):
        w = 2 * np.pi * f
        blocks.append((np.array([[0.0, 1.0], [-w**2, -2 * zeta * w]]), np.array([[w**2, 2 * zeta * w]])))
    a = np.block([[blocks[0][0], np.zeros((2, 2))], [np.zeros((2, 2)), blocks[1][0]]])
    b = np.array([[0.0], [1.0], [0.0], [1.0]])
    c = 0.5 * np.hstack([blocks[0][1], blocks[1][1]])
    return signal.cont2discrete((a, b, c, np.zeros((1, 1))), DT, method="bilinear")[:4]


def test_the_estimate_fits_ringing_lines_a_window_cannot_tell_apart():
    """Modes at 28 and 31 Hz, zeta = 1/600: the glide from 20 to 45 Hz sets both ringing for
    seconds. 3 Hz apart, they lie 0.3 cycles apart in a 0.1 s window, so the windows cannot
    fit both (their lines leave the steps after the glide 2-14 % off); the estimate, over
    at least two windows, searches further lines beside the windows' and comes within 2e-3 of
    the exact steady state at every one of them."""
    steps = np.array([20.0, 45.0, 60.0, 80.0])
    system = two_mode_system(28.0, 31.0, 1 / 600)
    rec = measure_stepped(advancer(system), [0.0], steps, DT, 1e-4, rule(0.02, steps=steps), [0])
    exact = exact_response(system, rec.step_frequency)
    t, x = rec.excitation.time, rec.excitation.displacement

    def error(lines):
        est = stepped_sine_frf(t, x, rec.outputs, rec.step_frequency, rec.measure_slices, lines)
        return np.abs(est.H[0] / exact - 1.0)

    after = rec.step_frequency > 20.0
    for lines, windows in zip(rec.lines_hz, rec.window_lines_hz):
        known = windows[np.isfinite(windows)]
        np.testing.assert_array_equal(lines[:known.size], known, "the windows' lines come first")
    assert (np.isfinite(rec.lines_hz[after]).sum(axis=1) > np.isfinite(rec.window_lines_hz[after]).sum(axis=1)).all()
    assert error(rec.lines_hz)[after].max() < 2e-3, f"error {error(rec.lines_hz)}"
    assert error(rec.window_lines_hz)[after].min() > 5e-3, f"windows' lines: error {error(rec.window_lines_hz)}"


def test_a_step_beside_a_known_line_measures_in_windows_that_separate_it(monkeypatch):
    """zeta = 1/600, steps run 45, 60, 33 Hz: at 33 Hz the 30 Hz mode (found ringing at 60 Hz)
    is 3 Hz away, closer than half a cycle per 0.12 s window, so it cannot be fitted there and
    the step does not settle in its longest dwell. After the least four windows the step
    measures in windows long enough to fit the line (the four merged into them): it settles
    in under 30 % of the longest dwell, within 0.1 % of the exact steady state. Without
    the longer windows it runs to the longest dwell, unsettled, 1 % off."""
    steps = np.array([45.0, 60.0, 33.0])
    rec, err = run(rule(0.02, steps=steps), zeta=1 / 600, steps=steps)
    at = rec.step_frequency == 33.0
    assert_close(rec.window_lines_hz[at, 0], F_N, atol=0.1, quantity="fitted line [Hz]")
    window = np.diff(rec.measure_slices[at][0])[0] / (rec.windows[at][0] - rec.windows[at][0] // 2) * DT
    assert window >= 1.25 * 0.5 / 3.0 - DT, f"window {window} s does not separate 3 Hz"
    assert rec.settled[at].all() and rec.dwell_s[at][0] < 0.3 * 4.0, f"dwell {rec.dwell_s[at]} s"
    assert abs(err[at][0]) < 1e-3, f"relative error {err[at]}"
    monkeypatch.setattr("harness.stepped._separating_windows", lambda f, window_s, lines: 1)
    short, err_short = run(rule(0.02, steps=steps), zeta=1 / 600, steps=steps)
    assert not short.settled[at].any() and short.dwell_s[at][0] > 3.9 and abs(err_short[at][0]) > 5e-3
    assert np.isnan(short.window_lines_hz[at, 0]).all()
    others = ~at
    np.testing.assert_array_equal(rec.measure_slices[others], short.measure_slices[others])


def test_longest_dwell_ends_an_unsettled_step():
    rec, _ = run(rule(1e-6, max_dwell_s=0.6), noise=5e-6)
    assert not rec.settled.any(), "a tolerance of 1e-6 cannot be met through noise in 0.6 s"
    assert (rec.windows >= 4).all(), "at least four windows per step"
    too_long = rec.dwell_s > 0.6 + 1e-9
    assert (rec.windows[too_long] == 4).all(), "only the four-window minimum may exceed the limit"


def test_a_start_near_a_mode_ramps_over_beats_and_its_first_window_is_steady():
    """The presets' rule (SweepSettings.dwell_rule) started from rest 1.5 Hz below a mode of
    damping 1/600, which rings for seconds: its ramp over RAMP_BEATS beats leaves the first
    0.1 s window within 0.5 % of the exact response, where 2 cycles leave it tens of
    percent off; a step more than the windows' line separation (5 Hz) away, or with no
    modes given, starts over STEP_RAMP_CYCLES; at the mode itself the ramp is half the
    longest dwell."""
    from harness.presets import PAPER, RAMP_BEATS, STEP_RAMP_CYCLES

    system, f0 = sdof_system(1.0 / 600.0), F_N - 1.5
    paper = PAPER.dwell_rule([f0, 29.0], modes_hz=[F_N, 45.0])
    assert paper.ramp_cycles == int(np.ceil(RAMP_BEATS * f0 / 1.5)) <= paper.settle_cycles[0]
    assert paper.settle_cycles[1] == PAPER.dwell_rule([f0, 29.0], modes_hz=()).settle_cycles[1]
    errors = []
    for ramp in (paper.ramp_cycles, STEP_RAMP_CYCLES):
        r = DwellRule(np.array([ramp]), paper.measure_cycles[:1], 0.05, ramp)
        rec = measure_stepped(advancer(system), [0.0], [f0], DT, 1e-4, r, [0])
        est = stepped_sine_frf(rec.excitation.time, rec.excitation.displacement, rec.outputs,
                               rec.step_frequency, rec.measure_slices, rec.lines_hz)
        errors.append(abs(est.H[0, 0] / exact_response(system, rec.step_frequency)[0] - 1.0))
    assert errors[0] < 5e-3 and errors[1] > 0.2, f"first window's error, ramped and after 2 cycles: {errors}"
    for far in (PAPER.dwell_rule([20.0], modes_hz=[F_N]), PAPER.dwell_rule([f0], modes_hz=())):
        assert far.ramp_cycles == STEP_RAMP_CYCLES
    at = PAPER.dwell_rule([F_N], modes_hz=[F_N])
    assert at.ramp_cycles == int(0.5 * PAPER.max_dwell_s * F_N) == at.settle_cycles[0]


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


# ------------------------------------------------------------------------ validation


def open_loop(frequencies, dt, rule_):
    return stepped_sine(frequencies, dt, 1e-4, rule_)


def closed_loop(frequencies, dt, rule_):
    return measure_stepped(advancer(sdof_system()), [0.0], frequencies, dt, 1e-4, rule_, [0])


@pytest.mark.parametrize("run", [open_loop, closed_loop])
@pytest.mark.parametrize("frequencies, dt, change, pattern", [
    ([10.0, -1.0], DT, {}, r"^frequencies\[1\] = -1\.0: must be > 0$"),
    ([10.0, 6000.0], DT, {}, (r"^frequencies\[1\] = 6000\.0: must be below the Nyquist frequency "
                              r"1/\(2 dt\) = 5000 Hz of dt = 0\.0001 s$")),
    ([[10.0, 20.0]], DT, {}, r"^frequencies = \[\[10\.0, 20\.0\]\]: give one frequency per step \(1-D, "),
    ([], DT, {}, r"^frequencies = \[\]: give one frequency per step \(1-D, at least one\)$"),
    ([10.0, 20.0], -1e-4, {}, r"^dt = -0\.0001: must be > 0$"),
    ([10.0, 20.0], DT, dict(measure_cycles=np.array([3])),
     r"^DwellRule\.measure_cycles = array\(\[3\]\): give one integer per step \(2\)$"),
    ([10.0, 20.0], DT, dict(measure_cycles=np.array([3, 0])),
     r"^DwellRule\.measure_cycles\[1\] = 0: must be an integer in \[1, inf\]$"),
    ([10.0, 20.0], DT, dict(settle_cycles=np.array([3.0, 3.0])),
     r"^DwellRule\.settle_cycles\[0\] = 3\.0: must be an integer$"),
    ([10.0, 20.0], DT, dict(ramp_cycles=4), r"^DwellRule\.ramp_cycles = 4: must be <= settle_cycles\[0\] = 3 "),
    ([10.0, 20.0], DT, dict(transition_s=0.0), r"^DwellRule\.transition_s = 0\.0: must be > 0$"),
])
def test_bad_schedule_is_refused_with_the_field_named(run, frequencies, dt, change, pattern):
    """The fixed-dwell signal and the run share their checks: the same message from both."""
    with pytest.raises(InputError, match=pattern):
        run(frequencies, dt, dataclasses.replace(fixed(2, 3, 3, 2), **change))


@pytest.mark.parametrize("change, pattern", [
    (dict(tolerance=-0.1), r"^DwellRule\.tolerance = -0\.1: must lie in \[0, 1\)$"),
    (dict(max_dwell_s=0.0), r"^DwellRule\.max_dwell_s = 0\.0: must be > 0$"),
    (dict(max_dwell_s=np.inf), r"^DwellRule\.max_dwell_s = inf: must be a finite number$"),
])
def test_bad_dwell_until_steady_is_refused_with_the_field_named(change, pattern):
    with pytest.raises(InputError, match=pattern):
        closed_loop(STEPS, DT, dataclasses.replace(rule(0.01), **change))


def test_a_signal_made_beforehand_cannot_dwell_until_steady():
    with pytest.raises(InputError,
                       match=r"^DwellRule\.tolerance = 0\.01: must be 0 for a signal made beforehand"):
        stepped_sine(STEPS, DT, 1e-4, rule(0.01))


def test_a_run_needs_a_judged_output():
    with pytest.raises(InputError, match=r"^judged = \[\]: give at least one output row$"):
        measure_stepped(advancer(sdof_system()), [0.0], STEPS, DT, 1e-4, rule(0.01), [])


def test_progress_reports_every_step_and_leaves_the_record_unchanged():
    seen = []
    system = sdof_system()
    rec = measure_stepped(advancer(system), [0.0], STEPS, DT, 1e-4, rule(0.01), [0],
                          progress=lambda done, total, t: seen.append((done, total, t)))
    assert [s[:2] for s in seen] == [(k, STEPS.size) for k in range(STEPS.size + 1)]
    times = np.array([s[2] for s in seen])
    assert np.all(np.diff(times) > 0)
    assert times[-1] == pytest.approx(rec.excitation.time[-1] + DT, abs=DT)
    again = measure_stepped(advancer(system), [0.0], STEPS, DT, 1e-4, rule(0.01), [0])
    assert np.array_equal(rec.outputs, again.outputs)


# ---------------------------------------------------------------- peak refinement

def sdof_h(f, f_n, zeta):
    """Base-excitation transmissibility of an SDOF at f [Hz]."""
    r = np.asarray(f) / f_n
    return (1 + 2j * zeta * r) / (1 - r**2 + 2j * zeta * r)


def dense_peak(magnitude, lo, hi):
    """Frequency [Hz] of the largest magnitude in [lo, hi], on a 1e-4 Hz grid."""
    f = np.arange(lo, hi, 1e-4)
    return f[np.argmax(magnitude(f))]


def test_refinement_locates_both_peaks_within_resolution():
    """A response with two peaks (25 Hz, zeta 0.02; 33 Hz, zeta 0.005) on a coarse grid: each
    peak's largest step lies within the resolution of the analytic peak, with measured
    neighbours within it on both sides; a small local maximum is left alone."""
    def magnitude(f):
        return np.abs(sdof_h(f, 25.0, 0.02) + sdof_h(f, 33.0, 0.005) + 0.01 * np.sin(f))

    coarse = [5.0, 10.0, 15.0, 20.0, 24.0, 28.0, 32.0, 36.0, 42.0, 55.0, 75.0, 100.0]
    refine = PeakRefinement(output=0, resolution_hz=0.1)
    f = refined_frequencies(coarse, magnitude, refine)
    assert np.all(np.diff(f) > 0) and set(coarse) <= set(f.tolist())
    m = magnitude(f)
    for lo, hi in ((22.0, 27.0), (31.0, 35.0)):
        peak = dense_peak(magnitude, lo, hi)
        inside = np.flatnonzero((f > lo) & (f < hi))
        i = inside[np.argmax(m[inside])]
        assert abs(f[i] - peak) <= 0.1
        assert f[i] - f[i - 1] <= 0.1 + 1e-9 and f[i + 1] - f[i] <= 0.1 + 1e-9
    assert len(f) - len(coarse) <= refine.max_steps
    assert np.all(np.isin(f[f > 40.0], coarse))  # no step added where |H| is below a tenth of the peak


def test_refinement_budget_and_errors():
    """The budget bounds the added steps; a bad refinement is refused naming the field."""
    def magnitude(f):
        return np.abs(sdof_h(f, 30.0, 1e-4))

    f = refined_frequencies([10.0, 29.0, 31.5, 60.0], magnitude, PeakRefinement(output=0, max_steps=2))
    assert f.size == 6
    for field, value in (("resolution_hz", 0.0), ("peak_fraction", 1.5), ("max_steps", -1)):
        with pytest.raises(InputError, match=field):
            refined_frequencies([10.0, 30.0], magnitude, PeakRefinement(output=0, **{field: value}))
    with pytest.raises(InputError, match="PeakRefinement.output"):
        measure_stepped(advancer(sdof_system()), [0.0], [10.0], DT, 1e-4, fixed(3, 3, 2, 2), [0],
                        refine=PeakRefinement(output=1))


@pytest.mark.parametrize("order", [1, -1], ids=["up", "down"])
def test_measure_stepped_refines_the_peak_of_a_linear_system(order):
    """Dwell until steady with a refinement on the discrete SDOF, steps run upward or downward:
    the largest step lies within 0.1 Hz of the exact response's peak, its estimate within the
    tolerance of the exact value there, and the steps come back in ascending frequency with
    their own settle records."""
    system = sdof_system()
    coarse = np.array([10.0, 20.0, 26.0, 29.0, 33.0, 40.0, 60.0])[::order]
    rule = DwellRule(np.full(coarse.size, 6), np.full(coarse.size, 3), 0.05, 2, tolerance=2e-3,
                     max_dwell_s=4.0)
    refine = PeakRefinement(output=0, resolution_hz=0.1, settle_s=0.2, measure_s=0.1)
    rec = measure_stepped(advancer(system), [0.0], coarse, DT, 1e-4, rule, [0], refine=refine)
    f = rec.step_frequency
    assert np.all(np.diff(f) > 0) and f.size > coarse.size and rec.settled.all()
    est = stepped_sine_frf(rec.excitation.time, rec.excitation.displacement, rec.outputs[0], f,
                           rec.measure_slices)
    h = np.abs(est.H)
    i = int(np.argmax(h))
    peak = dense_peak(lambda x: np.abs(exact_response(system, x)), 28.0, 32.0)
    assert abs(f[i] - peak) <= 0.1
    assert_close(h[i], abs(exact_response(system, [f[i]])[0]), rtol=5e-3, quantity="peak step |H|")

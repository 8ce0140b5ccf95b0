"""Tests of harness.excitation against closed forms, scipy's chirp and finite differences
(the stepped sine made of its blocks is tested in test_stepped.py)."""

import numpy as np
import pytest
from conftest import assert_close, central_difference, second_difference
from scipy import signal

from harness import excitation as ex
from mgsp_core.validation import InputError

T = np.linspace(0.0, 2.0, 20001)


# ------------------------------------------------------------------ deterministic cores


def test_chirp_phase_matches_closed_form_and_scipy():
    f_s, f_end, t_end = 5.0, 300.0, 2.0
    expected = 2 * np.pi * (f_s * T + (f_end - f_s) * T**2 / (2 * t_end))
    assert_close(ex.chirp_phase(T, f_s, f_end, t_end), expected, rtol=1e-14,
                 quantity="linear chirp phase")
    # scipy's chirp is cos(phase + phi); phi = -90 deg makes it the paper's sine.
    assert_close(np.sin(ex.chirp_phase(T, f_s, f_end, t_end)),
                 signal.chirp(T, f0=f_s, t1=t_end, f1=f_end, method="linear", phi=-90),
                 atol=1e-9, quantity="sin(linear chirp phase) vs scipy.signal.chirp")


def test_chirp_frequency_is_phase_rate():
    f_s, f_end, t_end = 5.0, 300.0, 2.0
    assert_close(ex.chirp_frequency(T, f_s, f_end, t_end),
                 f_s + (f_end - f_s) * T / t_end, rtol=1e-14,
                 quantity="linear chirp frequency")
    dt = T[1] - T[0]
    # The phase is quadratic in t: its central difference is exact up to round-off.
    assert_close(central_difference(ex.chirp_phase(T, f_s, f_end, t_end), dt) / (2 * np.pi),
                 ex.chirp_frequency(T[1:-1], f_s, f_end, t_end), rtol=1e-8,
                 quantity="d(linear chirp phase)/dt / 2 pi")


def test_log_sweep_phase_matches_closed_form_and_scipy():
    f_s, f_end, t_end = 5.0, 300.0, 2.0
    r = f_end / f_s
    expected = 2 * np.pi * f_s * t_end / np.log(r) * (r ** (T / t_end) - 1)
    assert_close(ex.log_sweep_phase(T, f_s, f_end, t_end), expected, rtol=1e-12,
                 quantity="log sweep phase")
    assert_close(np.sin(ex.log_sweep_phase(T, f_s, f_end, t_end)),
                 signal.chirp(T, f0=f_s, t1=t_end, f1=f_end, method="logarithmic",
                              phi=-90),
                 atol=1e-9, quantity="sin(log sweep phase) vs scipy.signal.chirp")


def test_log_sweep_frequency_is_phase_rate():
    f_s, f_end, t_end = 5.0, 300.0, 2.0
    f = ex.log_sweep_frequency(T, f_s, f_end, t_end)
    assert_close(f[[0, -1]], [f_s, f_end], rtol=1e-14, quantity="log sweep end frequencies")
    dt = T[1] - T[0]
    # Truncation error of the central difference: phi''' dt^2 / 6, relative (ln r dt / t_end)^2 / 6.
    assert_close(central_difference(ex.log_sweep_phase(T, f_s, f_end, t_end), dt) / (2 * np.pi),
                 f[1:-1], rtol=1e-8, quantity="d(log sweep phase)/dt / 2 pi")


def test_taper_values_and_smoothness():
    duration, t_ramp = 1.0, 0.2
    t = np.linspace(-0.1, 1.1, 120001)
    w, dw, d2w = ex.taper(t, duration, t_ramp)
    assert_close(w[(t > t_ramp) & (t < duration - t_ramp)], 1.0, atol=0.0,
                 quantity="taper plateau")
    assert_close(w[(t < 0) | (t > duration)], 0.0, atol=0.0, quantity="taper outside window")
    assert_close(w, w[::-1], atol=1e-12, quantity="taper symmetry")
    # C2: value, slope and curvature are continuous at the four joints.
    for joint in (0.0, t_ramp, duration - t_ramp, duration):
        k = np.argmin(np.abs(t - joint))
        for name, values, scale in (("w", w, 1.0), ("dw/dt", dw, 1 / t_ramp),
                                    ("d2w/dt2", d2w, 1 / t_ramp**2)):
            # A jump would be O(scale); continuity leaves O(dt / t_ramp) = 5e-5.
            assert_close(values[k - 1], values[k + 1], atol=1e-2 * scale,
                         quantity=f"taper {name} across t = {joint}")
    dt = t[1] - t[0]
    assert_close(central_difference(w, dt), dw[1:-1], atol=1e-5 / t_ramp,
                 quantity="taper dw/dt vs finite difference")
    # The jerk jumps at the joints (the taper is C2, not C3): O(dt / t_ramp) error there.
    assert_close(central_difference(dw, dt), d2w[1:-1], atol=1e-3 / t_ramp**2,
                 quantity="taper d2w/dt2 vs finite difference")


def test_zero_ramp_taper_is_rectangular():
    t = np.linspace(0.0, 1.0, 11)
    w, dw, d2w = ex.taper(t, 1.0, 0.0)
    assert_close(w, 1.0, quantity="rectangular taper")
    assert_close(np.hstack([dw, d2w]), 0.0, quantity="rectangular taper derivatives")


# --------------------------------------------------------------------------- sweeps


def test_linear_sweep_is_paper_equation_7():
    f_s, f_end, t_end, dt = 5.0, 300.0, 4.0, 1e-4
    e = ex.linear_sweep(f_s, f_end, t_end, dt, 1.0)
    t = e.time
    u = np.sin(2 * np.pi * (f_s + (f_end - f_s) * t / (2 * t_end)) * t)
    assert_close(t, dt * np.arange(t.size), rtol=1e-15, quantity="time grid")
    assert t[-1] == pytest.approx(t_end), "time grid must end at t_end"
    assert_close(e.displacement, u, atol=1e-12, quantity="displacement vs paper Eq. 7")
    assert_close(e.frequency, f_s + (f_end - f_s) * t / t_end, rtol=1e-14,
                 quantity="instantaneous frequency")


SWEEP_CASES = [
    (ex.linear_sweep, "displacement", 2e-3),
    (ex.linear_sweep, "acceleration", 9.81),
    (ex.log_sweep, "displacement", 2e-3),
    (ex.log_sweep, "acceleration", 9.81),
]


@pytest.mark.parametrize("sweep, kind, amplitude", SWEEP_CASES)
def test_sweep_derivatives_match_finite_differences(sweep, kind, amplitude):
    """Analytic velocity and acceleration against O(dt^2) central differences.

    With omega dt <= 2 pi 40 Hz 1e-5 s = 2.5e-3 the relative truncation error is about
    (omega dt)^2 / 6 = 1e-6; the taper's jerk jumps at its joints add O(dt) locally.
    """
    dt = 1e-5
    e = sweep(2.0, 40.0, 1.0, dt, amplitude, amplitude_kind=kind, t_ramp=0.2, t_tail=0.1)
    v_scale, a_scale = np.abs(e.velocity).max(), np.abs(e.acceleration).max()
    assert_close(central_difference(e.displacement, dt), e.velocity[1:-1],
                 atol=1e-5 * v_scale, quantity=f"{kind} {sweep.__name__} velocity")
    assert_close(second_difference(e.displacement, dt), e.acceleration[1:-1],
                 atol=1e-5 * a_scale, quantity=f"{kind} {sweep.__name__} acceleration")
    assert_close(central_difference(e.velocity, dt), e.acceleration[1:-1],
                 atol=1e-5 * a_scale, quantity=f"{kind} {sweep.__name__} dv/dt")


@pytest.mark.parametrize("sweep, kind, amplitude", SWEEP_CASES)
def test_tapered_sweep_starts_and_ends_at_rest(sweep, kind, amplitude):
    dt = 1e-4
    e = sweep(5.0, 100.0, 2.0, dt, amplitude, amplitude_kind=kind, t_ramp=0.1, t_tail=0.5)
    tail = e.time > 2.0
    assert_close(e.frequency[tail], 0.0, quantity="frequency in ring-down tail")
    for name, values in (("displacement", e.displacement), ("velocity", e.velocity),
                         ("acceleration", e.acceleration)):
        assert_close(values[tail], 0.0, quantity=f"{name} in ring-down tail")
        assert_close(values[0], 0.0, atol=1e-12 * np.abs(values).max(),
                     quantity=f"{name} at t = 0")
    # No jump into the tail: the last swept sample is at rest to the C2 order (dt/t_ramp)^2.
    last = np.flatnonzero(~tail)[-1]
    for name, values in (("displacement", e.displacement), ("velocity", e.velocity),
                         ("acceleration", e.acceleration)):
        assert abs(values[last]) <= 1e-3 * np.abs(values).max(), \
            f"{name} jumps at the end of the sweep: {values[last]!r}"


@pytest.mark.parametrize("sweep, frequency_law", [(ex.linear_sweep, ex.chirp_frequency),
                                                   (ex.log_sweep, ex.log_sweep_frequency)])
def test_sweep_amplitude_laws(sweep, frequency_law):
    f_s, f_end, t_end, dt, t_ramp = 5.0, 100.0, 4.0, 1e-4, 0.2
    e_d = sweep(f_s, f_end, t_end, dt, 1e-3, t_ramp=t_ramp)
    e_a = sweep(f_s, f_end, t_end, dt, 9.81, amplitude_kind="acceleration", t_ramp=t_ramp)
    f = frequency_law(e_d.time, f_s, f_end, t_end)
    # Same carrier: the acceleration-amplitude sweep is the displacement one rescaled.
    assert_close(e_a.displacement, e_d.displacement / 1e-3 * 9.81 / (2 * np.pi * f) ** 2,
                 atol=1e-15, quantity="displacement envelope a / (2 pi f)^2")
    middle = (e_d.time > t_ramp) & (e_d.time < t_end - t_ramp)
    assert np.abs(e_d.displacement[middle]).max() == pytest.approx(1e-3, rel=1e-3), \
        "displacement amplitude of the displacement-amplitude sweep"
    peak_acc = np.abs(e_a.acceleration[middle])
    assert peak_acc.max() == pytest.approx(9.81, rel=1e-2), \
        "acceleration amplitude of the acceleration-amplitude sweep"


def test_untapered_sweep_velocity_jumps_as_paper():
    e = ex.linear_sweep(5.0, 300.0, 1.0, 1e-4, 1.0)
    assert e.velocity[0] == pytest.approx(2 * np.pi * 5.0), \
        "velocity at t = 0 of the untapered sweep (2 pi f_s A)"


# ------------------------------------------------------------ phase-continuous sine


def test_smoothstep_closed_form():
    s = np.linspace(0.0, 1.0, 100001)
    step, integral, dstep, d2step = ex.smoothstep(s)
    assert_close(step[[0, -1]], [0.0, 1.0], atol=1e-15, quantity="S at the ends")
    assert_close(dstep[[0, -1]], 0.0, atol=1e-15, quantity="S' at the ends")
    assert_close(d2step[[0, -1]], 0.0, atol=1e-12, quantity="S'' at the ends")
    ds = s[1] - s[0]
    assert_close(central_difference(step, ds), dstep[1:-1], atol=1e-8, quantity="S'")
    assert_close(central_difference(dstep, ds), d2step[1:-1], atol=1e-7, quantity="S''")
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (step[1:] + step[:-1]) * ds)])
    assert_close(integral, trapezoid, atol=1e-10, quantity="integral of S")
    assert integral[-1] == pytest.approx(0.5, abs=1e-15), "mean of S over [0, 1] is 1/2"


def test_resampling_keeps_the_signal_and_moves_only_the_grid():
    """After `resample` the samples lie every new dt from the next sample of the old grid,
    and every sample holds the signal of one unresampled sine at its time (the phase and
    the glide do not depend on the grid); the same dt leaves the grid bitwise as it was."""
    dt, amp = 1e-4, 1e-3
    same = ex.ContinuousSine(10.0, dt, amp, ramp_s=0.05)
    first = same.dwell(0.0123)
    same.resample(dt)
    plain = ex.ContinuousSine(10.0, dt, amp, ramp_s=0.05)
    plain.dwell(0.0123)
    np.testing.assert_array_equal(same.dwell(0.2).time, plain.dwell(0.2).time)
    sine = ex.ContinuousSine(10.0, dt, amp, ramp_s=0.05)
    blocks = [sine.dwell(0.0123)]
    sine.resample(3e-4)
    blocks += [sine.glide(40.0, 0.05)]
    sine.resample(5e-5)
    blocks += [sine.dwell(0.1)]
    record = ex.concatenate(blocks)
    steps = [np.diff(b.time) for b in blocks]
    assert_close(steps[1], 3e-4, atol=1e-15, quantity="sample interval after resample(3e-4)")
    assert_close(steps[2], 5e-5, atol=1e-15, quantity="sample interval after resample(5e-5)")
    assert blocks[1].time[0] == first.time[-1] + dt, "the next sample keeps its time on the old grid"
    # the reference: the same schedule on a 1e-5 s grid, which holds every resampled time
    ref = ex.ContinuousSine(10.0, 1e-5, amp, ramp_s=0.05)
    fine = ex.concatenate([ref.dwell(0.0123), ref.glide(40.0, 0.05), ref.dwell(0.1)])
    k = np.rint(record.time / 1e-5).astype(int)
    assert_close(record.time, fine.time[k], atol=1e-15, quantity="sample times on the reference grid")
    for name, scale in (("displacement", amp), ("velocity", amp * 2 * np.pi * 40),
                        ("acceleration", amp * (2 * np.pi * 40) ** 2), ("frequency", 40.0)):
        assert_close(getattr(record, name), getattr(fine, name)[k], atol=1e-11 * scale,
                     quantity=f"{name} of the resampled sine")
    with pytest.raises(InputError, match=r"^dt = 0\.0: must be > 0$"):
        sine.resample(0.0)
    with pytest.raises(InputError, match=r"^frequency = 40\.0: must be below the Nyquist frequency"):
        sine.resample(0.02)


def test_continuous_sine_blocks_join_without_seams():
    """Two blocks equal one block of the same total length, and a glide's phase advance is
    2 pi T (f_a + f_b) / 2, the integral of its frequency."""
    dt, amp = 1e-4, 1e-3
    one = ex.ContinuousSine(10.0, dt, amp, ramp_s=0.05)
    whole = one.dwell(0.5)
    two = ex.ContinuousSine(10.0, dt, amp, ramp_s=0.05)
    split = ex.concatenate([two.dwell(0.123), two.dwell(0.377)])
    for name in ("time", "displacement", "velocity", "acceleration", "frequency"):
        assert_close(getattr(split, name), getattr(whole, name), atol=1e-15 * (1 + amp * 1e5),
                     quantity=f"{name} of split blocks")
    phase0 = two.phase
    glide = two.glide(40.0, 0.2)
    assert two.phase - phase0 == pytest.approx(2 * np.pi * 0.2 * 25.0, rel=1e-13), "glide phase"
    assert_close(glide.frequency[[0]], 10.0, atol=1e-12, quantity="glide start frequency")
    assert two.frequency == 40.0 and two.time == pytest.approx(0.7, abs=1e-15)
    after = two.dwell(0.1)
    assert_close(after.frequency, 40.0, atol=0.0, quantity="frequency after the glide")
    assert after.time[0] == pytest.approx(0.7, abs=dt), "blocks continue the sample grid"


# ------------------------------------------------------------------------ validation

GOOD = dict(f_s=5.0, f_end=300.0, t_end=1.0, dt=1e-4, amplitude=1e-3)


@pytest.mark.parametrize("sweep", [ex.linear_sweep, ex.log_sweep])
@pytest.mark.parametrize("name, value, pattern", [
    ("f_s", 0.0, r"^f_s = 0\.0: must be > 0$"),
    ("f_s", np.nan, r"^f_s = nan: must be a finite number$"),
    ("f_end", 4.0, r"^f_end = 4\.0: must be > f_s = 5 Hz$"),
    ("f_end", 6000.0, (r"^f_end = 6000\.0: must be below the Nyquist frequency 1/\(2 dt\) = 5000 Hz of "
                       r"dt = 0\.0001 s$")),
    ("t_end", -1.0, r"^t_end = -1\.0: must be > 0$"),
    ("dt", 0.0, r"^dt = 0\.0: must be > 0$"),
    ("amplitude", np.inf, r"^amplitude = inf: must be a finite number$"),
    ("amplitude", -2.0, r"^amplitude = -2\.0: must be > 0$"),
])
def test_sweep_validation_messages(sweep, name, value, pattern):
    with pytest.raises(InputError, match=pattern):
        sweep(**{**GOOD, name: value})


@pytest.mark.parametrize("keyword, value, pattern", [
    ("amplitude_kind", "velocity", r"^amplitude_kind = 'velocity': choose from displacement, acceleration$"),
    ("t_ramp", 0.6, r"^t_ramp = 0\.6: must be <= t_end / 2 = 0\.5 s$"),
    ("t_ramp", -0.1, r"^t_ramp = -0\.1: must be >= 0$"),
    ("t_tail", -1.0, r"^t_tail = -1\.0: must be >= 0$"),
])
def test_sweep_keyword_validation_messages(keyword, value, pattern):
    with pytest.raises(InputError, match=pattern):
        ex.linear_sweep(**GOOD, **{keyword: value})


@pytest.mark.parametrize("args, pattern", [
    (dict(frequency=6000.0), r"^frequency = 6000\.0: must be below the Nyquist frequency"),
    (dict(ramp_s=-1.0), r"^ramp_s = -1\.0: must be >= 0$"),
    (dict(amplitude_kind="jerk"), r"^amplitude_kind = 'jerk': choose from"),
])
def test_continuous_sine_validation_messages(args, pattern):
    with pytest.raises(InputError, match=pattern):
        ex.ContinuousSine(**{**dict(frequency=10.0, dt=1e-4, amplitude=1e-3), **args})


def test_taper_validation_message():
    with pytest.raises(InputError, match=r"^t_ramp = 0\.6: must be <= duration / 2 = 0\.5 s$"):
        ex.taper(np.zeros(3), 1.0, 0.6)

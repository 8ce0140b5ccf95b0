"""Tests of harness.frf against exact FRFs of known digital filters and SDOF receptances."""

import numpy as np
import pytest
from scipy import signal

from harness import excitation as ex
from harness import frf
from harness.stepped import DwellRule, stepped_sine

DT = 1e-3  # s
PERIOD = 1024  # samples


def assert_close(actual, expected, *, rtol=0.0, atol=0.0, quantity):
    """assert_allclose whose failure message names the quantity."""
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=atol,
                               err_msg=f"{quantity} differs from its reference")


def assert_frf_matches(estimate, reference, rtol, quantity):
    """Relative magnitude and phase [rad] errors below `rtol`, DC and Nyquist bins out."""
    inner = slice(1, -1)
    assert_close(np.abs(estimate[..., inner]) / np.abs(reference[..., inner]), 1.0,
                 atol=rtol, quantity=f"|{quantity}| / |reference|")
    assert_close(np.angle(estimate[..., inner] / reference[..., inner]), 0.0, atol=rtol,
                 quantity=f"phase of {quantity} - reference phase [rad]")


def two_dof_impulse_response(dt, length):
    """Receptances x1/F1 and x2/F1 of a 2-DOF chain, ZOH-discretised, shape (2, length).

    Modes near 22.5 Hz and 45 Hz, damping about 1 %; truncated to `length` samples the
    response is a FIR filter whose FRF is known exactly from ``freqz``.
    """
    m = np.diag([1.0, 0.5])
    k = np.array([[6e4, -2e4], [-2e4, 2e4]])
    c = np.array([[6.0, -2.0], [-2.0, 2.0]])
    m_inv = np.linalg.inv(m)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-m_inv @ k, -m_inv @ c]])
    b = np.vstack([np.zeros((2, 1)), m_inv[:, :1]])
    cc = np.hstack([np.eye(2), np.zeros((2, 2))])
    discrete = signal.cont2discrete((a, b, cc, np.zeros((2, 1))), dt, method="zoh")
    impulse = np.zeros(length)
    impulse[0] = 1.0
    _, response, _ = signal.dlsim(discrete[:4] + (dt,), impulse)
    return response.T


def periodic_steady_state(taps, period, n_periods, rng):
    """Random-phase multisine of `period` samples and FIR outputs in periodic steady state.

    Every DFT bin of one period has unit magnitude (real at DC and Nyquist), so Pxx never
    vanishes. The first ``ceil(L / period)`` periods, which hold the FIR's start-up
    transient, are dropped: afterwards every window of one period (at any offset) is a
    circular shift of the period, and the output window is the circular convolution of
    the taps with the input window.

    Returns
    -------
    x : ndarray, shape (n_periods * period,)
    y : ndarray, shape (n_out, n_periods * period)
    """
    spectrum = np.exp(2j * np.pi * rng.random(period // 2 + 1))
    spectrum[[0, -1]] = 1.0
    one_period = np.fft.irfft(spectrum, n=period)
    warm_up = -(-taps.shape[-1] // period)
    x_full = np.tile(one_period, warm_up + n_periods)
    y_full = np.array([signal.oaconvolve(x_full, h)[:x_full.size] for h in taps])
    return x_full[warm_up * period:], y_full[:, warm_up * period:]


def exact_settings():
    """Boxcar window, segments of one period, no zero padding, 50 % overlap."""
    return frf.WelchSettings(window="boxcar", nperseg=PERIOD, nfft=PERIOD, overlap=0.5)


@pytest.fixture(scope="module")
def periodic_two_dof():
    """FIR taps (2, 3000), input (n,) and outputs (2, n) in periodic steady state."""
    taps = two_dof_impulse_response(DT, 3000)
    x, y = periodic_steady_state(taps, PERIOD, 16, np.random.default_rng(7))
    return taps, x, y


def true_frf(taps, frequency):
    """Exact FRF of FIR taps (n_out, L) at `frequency` [Hz], shape (n_out, n_f)."""
    return np.array([signal.freqz(h, 1.0, worN=frequency, fs=1.0 / DT)[1] for h in taps])


# ------------------------------------------------------------------------- settings


@pytest.mark.parametrize("n, nperseg, nfft", [(10000, 2222, 4096), (1000, 222, 256)])
def test_default_settings_are_matlab_tfestimate(n, nperseg, nfft):
    settings = frf.WelchSettings().resolved(n)
    assert settings.nperseg == nperseg, "nperseg = fix(n / 4.5) as MATLAB"
    assert settings.noverlap == nperseg // 2, "noverlap = 50 % of nperseg"
    assert settings.nfft == nfft, "nfft = max(256, next power of 2 of nperseg)"
    assert (n - settings.noverlap) // (nperseg - settings.noverlap) == 8, "8 segments"
    # MATLAB's hamming(L) is symmetric, as numpy's np.hamming.
    assert_close(settings.window_array(), np.hamming(nperseg), atol=1e-15,
                 quantity="default window vs symmetric Hamming")


def test_periodic_window_option_is_scipy_default():
    settings = frf.WelchSettings(symmetric_window=False).resolved(1000)
    assert_close(settings.window_array(), signal.get_window("hamming", 222), atol=1e-15,
                 quantity="periodic Hamming window")


def test_estimate_reports_resolved_settings_and_frequency_grid():
    x = np.random.default_rng(0).standard_normal(10000)
    estimate = frf.estimate_frf(x, 2.0 * x, DT)
    assert estimate.settings.nperseg == 2222 and estimate.settings.nfft == 4096, \
        "settings stored in the estimate must be resolved"
    assert_close(estimate.frequency, np.arange(2049) / (4096 * DT), rtol=1e-12,
                 quantity="frequency grid")
    assert_close(estimate.H, 2.0, rtol=1e-12, quantity="H1 of a pure gain")
    assert estimate.H.shape == (2049,), "H of a single output has shape (n_f,)"


# -------------------------------------------------------------- H1, H2 and coherence


def test_h1_is_exact_for_periodic_input(periodic_two_dof):
    """H1 of a FIR filter driven by a periodic multisine, segments of one period.

    With a boxcar window and nperseg = nfft = period, each (overlapping) segment of the
    steady-state records is a whole period, so its DFT satisfies Y[k] = H(f_k) X[k]
    exactly (circular convolution theorem) in every bin; Pxy / Pxx is then H(f_k) up to
    round-off, with no leakage and no averaging bias. The FIR taps are the truncated
    impulse response of a 2-DOF receptance, and H(f_k) is their ``freqz``.
    """
    taps, x, y = periodic_two_dof
    estimate = frf.estimate_frf(x, y, DT, exact_settings())
    assert estimate.H.shape == (2, PERIOD // 2 + 1), "H of two outputs is (n_out, n_f)"
    assert_frf_matches(estimate.H, true_frf(taps, estimate.frequency), 1e-6, "H1")


def test_h2_equals_h1_and_coherence_is_one_without_noise(periodic_two_dof):
    _, x, y = periodic_two_dof
    h1 = frf.estimate_frf(x, y, DT, exact_settings(), "H1")
    h2 = frf.estimate_frf(x, y, DT, exact_settings(), "H2")
    assert h2.estimator == "H2", "estimator recorded in the estimate"
    assert_frf_matches(h2.H, h1.H, 1e-9, "H2 vs H1")
    assert_close(h1.coherence, 1.0, atol=1e-9, quantity="noiseless coherence")


def test_output_noise_lowers_coherence_and_biases_h2_not_h1(periodic_two_dof):
    """White output noise of density S_nn on the exact periodic setup: the expected
    coherence per bin is 1 / (1 + S_nn / (|H|^2 S_xx)), H1 stays unbiased where the
    coherence is high and H2 = H1 / coherence is biased upwards where it is not."""
    taps, x, y = periodic_two_dof
    sigma = 0.1 * y.std(axis=-1, keepdims=True)
    noisy = y + sigma * np.random.default_rng(3).standard_normal(y.shape)
    settings = frf.WelchSettings(window="boxcar", nperseg=PERIOD, nfft=PERIOD, overlap=0.0)
    h1 = frf.estimate_frf(x, noisy, DT, settings, "H1")
    h2 = frf.estimate_frf(x, noisy, DT, settings, "H2")
    inner = slice(1, -1)
    reference = true_frf(taps, h1.frequency)[:, inner]
    s_xx = 2.0 * DT / PERIOD  # one-sided density of a unit-magnitude DFT bin
    expected = 1.0 / (1.0 + 2.0 * DT * sigma**2 / (np.abs(reference) ** 2 * s_xx))
    coherence = h1.coherence[:, inner]
    assert np.all(coherence < 1.0), "coherence with output noise must be < 1 in every bin"
    assert abs(np.median(coherence - expected)) < 0.06, \
        "coherence differs from 1 / (1 + S_nn / (|H|^2 S_xx))"
    assert_close(h1.H / h2.H, h1.coherence, rtol=1e-9, quantity="H1 / H2 vs coherence")
    high, low = expected > 0.8, (expected > 0.3) & (expected < 0.8)
    assert abs(np.median(np.abs(h1.H[:, inner] / reference)[high]) - 1.0) < 0.01, \
        "median |H1| / |H| where the coherence is high: H1 must be unbiased"
    assert np.median(np.abs(h2.H[:, inner] / reference)[low]) > 1.3, \
        "median |H2| / |H| where the coherence is low: H2 must be biased upwards"


def test_transmissibility_is_the_same_for_displacement_and_acceleration(periodic_two_dof):
    """Base acceleration = exact second derivative of the band-limited periodic base
    displacement (DFT times -(2 pi f)^2); the FIR commutes with it, so both pairs give
    the same ratio, exactly."""
    taps, x, _ = periodic_two_dof
    omega = 2.0 * np.pi * np.fft.rfftfreq(PERIOD, DT)
    acceleration_of = (lambda record: np.fft.irfft(
        -omega**2 * np.fft.rfft(record.reshape(-1, PERIOD), axis=-1), n=PERIOD).ravel())
    base = x[:8 * PERIOD]
    response = signal.oaconvolve(np.tile(base, 4), taps[1])[3 * base.size:4 * base.size]
    by_disp = frf.transmissibility(base, response, DT, "displacement", exact_settings())
    by_acc = frf.transmissibility(acceleration_of(base), acceleration_of(response), DT,
                                  "acceleration", exact_settings())
    assert by_disp.quantity == "displacement/displacement", "quantity of transmissibility"
    assert by_acc.quantity == "acceleration/acceleration", "quantity of transmissibility"
    assert_frf_matches(by_acc.H, by_disp.H, 1e-9, "acceleration transmissibility")
    assert_frf_matches(by_disp.H, true_frf(taps[1:], by_disp.frequency)[0], 1e-6,
                       "displacement transmissibility")


# ------------------------------------------------------------------------ stepped sine


@pytest.mark.parametrize("n_cycles", [7.37, 12.0])
def test_fundamental_recovers_amplitude_and_phase(n_cycles):
    f, dt, t0 = 12.5, 1e-4, 3.217  # 800 samples per cycle
    t = t0 + dt * np.arange(int(round(n_cycles / (f * dt))))
    amplitude, phase = 2.5e-3, 0.7
    record = amplitude * np.sin(2 * np.pi * f * t + phase) + 4e-4
    if float(n_cycles).is_integer():  # harmonics are orthogonal over whole cycles
        record += 1e-3 * np.sin(2 * np.pi * 2 * f * t) + 5e-4 * np.cos(2 * np.pi * 3 * f * t)
    phasor, residual = frf.fundamental(t, record, f)
    assert abs(phasor) == pytest.approx(amplitude, rel=1e-9), "fundamental amplitude"
    assert np.angle(phasor) == pytest.approx(phase, abs=1e-9), "fundamental phase [rad]"
    if not float(n_cycles).is_integer():
        assert residual < 1e-12 * amplitude, "fit residual of a pure sine plus offset"


def test_fundamental_of_several_records():
    f, t = 7.0, np.linspace(0.0, 1.0, 2001)
    records = np.array([np.sin(2 * np.pi * f * t), 3.0 * np.cos(2 * np.pi * f * t)])
    phasor, residual = frf.fundamental(t, records, f)
    assert_close(phasor, [1.0, 3.0j], atol=1e-12, quantity="phasors of two records")
    assert residual.shape == (2,), "one residual per record"


def test_a_fitted_line_keeps_a_ringing_mode_out_of_the_fundamental():
    """A 42 Hz fundamental and a 28.3 Hz line of the same amplitude in a 0.12 s window (as at
    the off-resonance steps of docs/studies/off-resonance-ringing.md): the fundamental alone
    absorbs part of the line; fitted with it, the phasor is exact."""
    t = 3.7 + np.arange(0, 0.12, 2e-5)
    x = 0.8 * np.sin(2 * np.pi * 42.0 * t + 0.3) + 0.8 * np.sin(2 * np.pi * 28.3 * t + 1.1) + 0.05
    alone, _ = frf.fundamental(t, x, 42.0)
    fitted, residual = frf.fundamental(t, x, 42.0, lines=[28.3])
    expected = 0.8 * np.exp(0.3j)
    assert abs(alone / expected - 1) > 0.02, "the line leaks into the fundamental fitted alone"
    assert_close(fitted, expected, rtol=1e-9, quantity="fundamental fitted with the line")
    assert residual < 1e-9, "two sinusoids and an offset are fitted exactly"
    same, _ = frf.fundamental(t, x, 42.0, lines=[np.nan])
    assert same == alone, "nan fits no line"
    with pytest.raises(ValueError, match="lines"):
        frf.fundamental(t, x, 42.0, lines=[42.0])


def test_ringing_lines_finds_the_ringing_modes_and_stops_at_one_too_close():
    """A decaying 28.3 Hz line (decay time 3.4 s) beside a 42 Hz fundamental and weaker noise, 1 s
    of record, and a weaker 99.3 Hz one: both are located to a small fraction of the record's
    1 Hz resolution, the stronger first; a fundamental within the separation of the largest
    line ends the search (they cannot be told apart)."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 1.0, 2e-5)
    ring = 0.5 * np.exp(-t / 3.4) * np.sin(2 * np.pi * 28.3 * t)
    x = np.vstack([np.sin(2 * np.pi * 42.0 * t) + ring + 0.01 * rng.standard_normal(t.size),
                   0.1 * np.sin(2 * np.pi * 42.0 * t + 1.0) + 0.2 * ring])
    lines = frf.ringing_lines(t, x, 42.0, separation_hz=5.0, lowest_hz=10.0, count=1)
    assert lines.shape == (1,) and abs(lines[0] - 28.3) < 0.05, f"line found at {lines} Hz"
    second = 0.05 * np.exp(-t / 2.0) * np.sin(2 * np.pi * 99.3 * t + 0.4)
    lines = frf.ringing_lines(t, x + second, 42.0, separation_hz=5.0, lowest_hz=10.0, count=3)
    assert abs(lines[0] - 28.3) < 0.05 and abs(lines[1] - 99.3) < 0.05, f"lines found at {lines} Hz"
    near = frf.ringing_lines(t, np.sin(2 * np.pi * 31.0 * t) + ring + 0.1 * np.sin(2 * np.pi * 60.0 * t), 31.0,
                             separation_hz=5.0, lowest_hz=10.0, count=2)
    assert np.isnan(near).all(), \
        "the largest line, 2.7 Hz from a 31 Hz fundamental, ends the search (the weaker one at 60 Hz is not fitted)"
    # a known line is taken as found: the search goes on from the next (here 99.3 Hz, even with
    # the known one placed 0.2 Hz off), and more known lines than count is an error
    lines = frf.ringing_lines(t, x + second, 42.0, separation_hz=5.0, lowest_hz=10.0, count=2, known=[28.5, np.nan])
    assert lines[0] == 28.5 and abs(lines[1] - 99.3) < 0.05, f"lines found at {lines} Hz"
    with pytest.raises(ValueError, match="known"):
        frf.ringing_lines(t, x, 42.0, separation_hz=5.0, lowest_hz=10.0, count=1, known=[28.3, 99.3])


def test_stepped_sine_frf_is_exact_for_fir_in_steady_state():
    """Each measure window starts >= 7 cycles (>= 33 ms) after the ramp-up or the frequency
    glide ends, longer than the 4 ms memory of the 41-tap FIR at dt = 1e-4 s; so the output
    there is exactly the steady sine |H| A sin(omega t + angle H)."""
    dt = 1e-4
    stepped = stepped_sine([5.0, 17.3, 60.0, 210.0], dt, 1e-3,
                           DwellRule(np.full(4, 10), np.full(4, 10), 0.05, 3))
    taps = signal.firwin(41, 80.0, fs=1.0 / dt)
    x = stepped.excitation.displacement
    y = np.array([signal.lfilter(taps, 1.0, x), signal.lfilter(-2.0 * taps, 1.0, x)])
    result = frf.stepped_sine_frf(stepped.excitation.time, x, y, stepped.step_frequency,
                                  stepped.measure_slices)
    expected = signal.freqz(taps, 1.0, worN=stepped.step_frequency, fs=1.0 / dt)[1]
    assert result.H.shape == (2, 4), "stepped-sine H of two outputs is (n_out, n_steps)"
    assert_close(np.abs(result.H[0]) / np.abs(expected), 1.0, atol=1e-9,
                 quantity="|H| at the steps")
    assert_close(np.angle(result.H[0] / expected), 0.0, atol=1e-9,
                 quantity="phase of H at the steps [rad]")
    assert_close(result.H[1], -2.0 * result.H[0], rtol=1e-12, quantity="second output H")
    assert_close(np.abs(result.input_phasor), 1e-3, rtol=1e-9,
                 quantity="input fundamental amplitude")
    assert np.all(result.output_distortion < 1e-9), "distortion of a linear steady state"


# ---------------------------------------------------------------- peaks and modes

FN, ZETA, K = 25.3, 0.02, 1e4  # Hz, -, N/m


def sdof_receptance(f, fn=FN, zeta=ZETA, k=K):
    """Exact receptance x/F [m/N] of a single-DOF oscillator at `f` [Hz]."""
    r = np.asarray(f) / fn
    return 1.0 / (k * (1.0 - r**2 + 2j * zeta * r))


def test_peak_picking_on_sdof_receptance():
    f = np.arange(0.0, 100.0, 0.5)
    resonance = FN * np.sqrt(1 - 2 * ZETA**2)
    peak_height = 1.0 / (2 * ZETA * np.sqrt(1 - ZETA**2) * K)
    coarse = frf.find_frf_peaks(f, sdof_receptance(f), interpolate=False)
    fine = frf.find_frf_peaks(f, sdof_receptance(f), interpolate=True)
    assert coarse.index.tolist() == fine.index.tolist() == [51], "one peak, near 25.5 Hz"
    assert fine.frequency[0] == pytest.approx(FN, rel=1e-2), "peak frequency vs f_n"
    assert abs(fine.frequency[0] - resonance) < abs(coarse.frequency[0] - resonance), \
        "parabolic interpolation must move the peak towards the resonance"
    assert abs(fine.magnitude[0] - peak_height) < abs(coarse.magnitude[0] - peak_height), \
        "parabolic interpolation must move the magnitude towards the true peak"
    assert fine.magnitude[0] == pytest.approx(peak_height, rel=5e-2), "peak magnitude"


def test_prominence_rejects_small_ripples():
    f = np.linspace(1.0, 100.0, 991)
    h = sdof_receptance(f) * (1.0 + 0.01 * np.sin(2 * np.pi * f / 3.0))
    peaks = frf.find_frf_peaks(f, h, prominence_db=3.0)
    assert peaks.index.size == 1, f"ripple peaks kept: {peaks.frequency}"


def test_modal_parameters_of_sdof_receptance():
    pytest.importorskip("sdypy.EMA", reason="modal_parameters needs sdypy-EMA")
    f = np.linspace(0.0, 100.0, 1001)
    h = sdof_receptance(f)
    peaks = frf.find_frf_peaks(f, h)
    modes = frf.modal_parameters(f, h, peaks.frequency, 5.0, 100.0)
    assert modes.natural_frequency[0] == pytest.approx(FN, rel=1e-2), "natural frequency"
    assert modes.damping_ratio[0] == pytest.approx(ZETA, rel=5e-2), "damping ratio"


def test_modal_parameters_of_two_modes():
    pytest.importorskip("sdypy.EMA", reason="modal_parameters needs sdypy-EMA")
    f = np.linspace(0.0, 200.0, 2001)
    h = sdof_receptance(f) + sdof_receptance(f, fn=90.0, zeta=0.05, k=2e4)
    peaks = frf.find_frf_peaks(f, h)
    modes = frf.modal_parameters(f, h, peaks.frequency, 5.0, 200.0)
    assert_close(modes.natural_frequency, [FN, 90.0], rtol=1e-2, quantity="natural frequencies")
    assert_close(modes.damping_ratio, [ZETA, 0.05], rtol=5e-2, quantity="damping ratios")


@pytest.mark.parametrize("case", ["log sweep, whole record", "noise, MATLAB defaults"])
def test_sdof_modal_parameters_from_time_records(case):
    """End to end: exact ZOH simulation of the SDOF, H1, peak picking, LSCF."""
    pytest.importorskip("sdypy.EMA", reason="modal_parameters needs sdypy-EMA")
    dt = 1e-3
    wn = 2 * np.pi * FN
    system = signal.cont2discrete(([1.0 / K], [1.0 / wn**2, 2 * ZETA / wn, 1.0]), dt,
                                  method="zoh")
    if case == "log sweep, whole record":
        x = ex.log_sweep(2.0, 200.0, 30.0, dt, 1.0, t_ramp=1.0, t_tail=5.0).displacement
        settings = frf.WelchSettings(window="boxcar", nperseg=x.size)
    else:
        x = np.random.default_rng(5).standard_normal(100_000)
        settings = frf.WelchSettings()
    y = signal.lfilter(np.squeeze(system[0]), system[1], x)
    estimate = frf.estimate_frf(x, y, dt, settings)
    band = (estimate.frequency > 5.0) & (estimate.frequency < 100.0)
    peaks = frf.find_frf_peaks(estimate.frequency[band], estimate.H[band], prominence_db=10)
    assert peaks.frequency == pytest.approx([FN], rel=1e-2), f"{case}: peak frequency"
    modes = frf.modal_parameters(estimate.frequency, estimate.H, peaks.frequency, 5.0, 100.0)
    assert modes.natural_frequency == pytest.approx([FN], rel=1e-2), \
        f"{case}: natural frequency"
    assert modes.damping_ratio == pytest.approx([ZETA], rel=5e-2), f"{case}: damping ratio"


# ------------------------------------------------------------------------ validation


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(estimator="H3"), r"estimator must be one of \('H1', 'H2'\), got 'H3'"),
    (dict(dt=0.0), r"dt must be a finite number > 0 s, got 0\.0"),
    (dict(y=np.zeros(999)), r"y must have shape \(n,\) or \(n_out, n\) with n = 1000, "
                            r"got \(999,\)"),
    (dict(x=np.zeros((2, 1000))), r"x must have shape \(n,\), got \(2, 1000\)"),
    (dict(settings=frf.WelchSettings(nperseg=2000)),
     r"nperseg must be an integer in \[2, 1000\] .*got 2000"),
    (dict(settings=frf.WelchSettings(overlap=1.0)), r"overlap must be in \[0, 1\), got 1\.0"),
    (dict(settings=frf.WelchSettings(nperseg=300, nfft=256)),
     r"nfft must be an integer >= nperseg = 300, got 256"),
])
def test_estimate_frf_validation_messages(kwargs, pattern):
    args = {**dict(x=np.zeros(1000), y=np.zeros(1000), dt=DT), **kwargs}
    with pytest.raises(ValueError, match=pattern):
        frf.estimate_frf(**args)


def test_transmissibility_rejects_unknown_kind():
    with pytest.raises(ValueError, match=r"kind must be one of .*, got 'force'"):
        frf.transmissibility(np.ones(1000), np.ones(1000), DT, kind="force")


def test_modal_parameters_lowers_the_order_where_lscf_is_singular(monkeypatch):
    """Where the high orders' equations are singular (as a noise-free FRF makes them, at an
    order that depends on the machine's rounding), the sweep is run again lower; where every
    order is, the error names the order asked for."""
    ema = pytest.importorskip("sdypy.EMA", reason="modal_parameters needs sdypy-EMA")
    f = np.linspace(0.0, 100.0, 1001)
    h = sdof_receptance(f)
    get_poles = ema.Model.get_poles
    tried = []

    def singular_above(limit):
        def fake(model, *args, **kwargs):
            tried.append(model.pol_order_high)
            if model.pol_order_high > limit:
                raise np.linalg.LinAlgError("Singular matrix")
            return get_poles(model, *args, **kwargs)
        return fake

    monkeypatch.setattr(ema.Model, "get_poles", singular_above(12))
    modes = frf.modal_parameters(f, h, [FN], 5.0, 100.0, pol_order_high=20)
    assert tried == [20, 18, 16, 14, 12]
    assert modes.natural_frequency[0] == pytest.approx(FN, rel=1e-2), "natural frequency"
    assert modes.damping_ratio[0] == pytest.approx(ZETA, rel=5e-2), "damping ratio"
    monkeypatch.setattr(ema.Model, "get_poles", singular_above(0))
    with pytest.raises(ValueError, match=r"pol_order_high = 20: LSCF's equations were singular"):
        frf.modal_parameters(f, h, [FN], 5.0, 100.0, pol_order_high=20)
    with pytest.raises(ValueError, match=r"pol_order_high = 2: must be an integer >= 4"):
        frf.modal_parameters(f, h, [FN], 5.0, 100.0, pol_order_high=2)


def test_modal_parameters_rejects_guess_outside_band():
    with pytest.raises(ValueError, match=r"approx_frequency must lie in \(f_lower, f_upper\)"):
        frf.modal_parameters(np.arange(100.0), np.ones(100), [150.0], 5.0, 99.0)


def test_find_frf_peaks_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match=r"H must have the shape \(n_f,\) of frequency"):
        frf.find_frf_peaks(np.arange(10.0), np.ones((2, 10)))


@pytest.mark.parametrize("zeta", [0.015, 0.03])
def test_full_record_estimator_gives_the_peak_of_a_swept_sdof(zeta):
    """A 30 Hz SDOF base-excitation transmissibility under the paper's 5-300 Hz sweep in 4 s
    with a ring-down tail: the sweep settings' full-record estimate matches the analytic
    peak within 0.5 % (and the whole curve in 20-40 Hz within 1 %); MATLAB's tfestimate
    defaults, which the quick preset uses as the paper did, bias it by more than 3 % (why
    ``estimator="full-record"`` is offered; the paper preset is a stepped sine)."""
    from harness.presets import SweepSettings

    wn, h = 2 * np.pi * 30.0, 5e-5
    sdof = signal.lti([2 * zeta * wn, wn ** 2], [1.0, 2 * zeta * wn, wn ** 2])
    sweep = ex.linear_sweep(5.0, 300.0, 4.0, h, 1e-4, t_ramp=0.02, t_tail=4.0 / (zeta * wn))
    _, y, _ = signal.lsim(sdof, sweep.displacement, sweep.time, interp=True)
    peaks = {}
    for name in ("full-record", "tfestimate"):
        s = SweepSettings(estimator=name).validated()
        est = frf.estimate_frf(sweep.displacement, y, h, s.frf_settings(sweep.time.size))
        band = (est.frequency > 20.0) & (est.frequency < 40.0)
        exact = sdof.freqresp(2 * np.pi * est.frequency[band])[1]
        peaks[name] = np.abs(est.H[band]).max() / np.abs(exact).max()
        if name == "full-record":
            assert_close(np.abs(est.H[band] / exact), 1.0, atol=0.01, quantity="full-record |H|")
    assert abs(peaks["full-record"] - 1.0) < 0.005, peaks
    assert abs(peaks["tfestimate"] - 1.0) > 0.03, peaks

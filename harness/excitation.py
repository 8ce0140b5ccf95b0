"""Base-motion excitation signals for FRF measurements (pure compute, no I/O).

Every generator returns an :class:`Excitation`: sampled time, displacement, velocity
and acceleration of the base, all evaluated from closed forms (no numerical
differentiation), plus the instantaneous frequency. Units are generic: a translational
input is in m, m/s, m/s^2 and a rotational one in rad, rad/s, rad/s^2.

All signals have the form ``x(t) = E(t) sin(phi(t))`` with a smooth envelope
``E(t) = A(t) w(t)``: ``A`` is the amplitude law (constant for a displacement amplitude,
``a / (2 pi f(t))**2`` for an acceleration amplitude ``a``) and ``w`` the cycloidal
taper of :func:`taper`, which is C2 so that the acceleration has no jump at the ends.
Velocity and acceleration follow from the exact product and chain rules.

The deterministic cores (:func:`chirp_phase`, :func:`chirp_frequency`,
:func:`log_sweep_phase`, :func:`log_sweep_frequency`, :func:`taper`, :func:`smoothstep`) are small pure
functions tested against their closed forms.
"""

from dataclasses import dataclass

import numpy as np

from mgsp_core.validation import check_choice, check_non_negative, check_positive, fail

AMPLITUDE_KINDS = ("displacement", "acceleration")


@dataclass(frozen=True)
class Excitation:
    """Sampled base motion.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times [s], uniform, starting at 0.
    displacement : ndarray, shape (n,)
        Base displacement [m or rad].
    velocity : ndarray, shape (n,)
        Analytic time derivative of `displacement` [m/s or rad/s].
    acceleration : ndarray, shape (n,)
        Analytic second time derivative of `displacement` [m/s^2 or rad/s^2].
    frequency : ndarray, shape (n,)
        Instantaneous frequency d(phase)/dt / (2 pi) [Hz]; 0 where no excitation is
        applied (ring-down tail).
    """

    time: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    frequency: np.ndarray


# ---------------------------------------------------------------- deterministic cores


def chirp_phase(t, f_s, f_end, t_end):
    """Phase of the paper's linear swept sine (Eq. 7).

    ``phi(t) = 2 pi (f_s + (f_end - f_s) t / (2 t_end)) t``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    f_s, f_end : float
        Start and end frequency [Hz].
    t_end : float
        Sweep duration [s].

    Returns
    -------
    ndarray, shape (n,)
        Phase [rad].
    """
    t = np.asarray(t, dtype=float)
    return 2.0 * np.pi * (f_s + (f_end - f_s) * t / (2.0 * t_end)) * t


def chirp_frequency(t, f_s, f_end, t_end):
    """Instantaneous frequency of :func:`chirp_phase`, ``f_s + (f_end - f_s) t / t_end``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    f_s, f_end : float
        Start and end frequency [Hz].
    t_end : float
        Sweep duration [s].

    Returns
    -------
    ndarray, shape (n,)
        Frequency [Hz].
    """
    t = np.asarray(t, dtype=float)
    return f_s + (f_end - f_s) * t / t_end


def log_sweep_phase(t, f_s, f_end, t_end):
    """Phase of the logarithmic (exponential) sweep.

    ``phi(t) = 2 pi f_s t_end / ln(r) (r**(t / t_end) - 1)`` with ``r = f_end / f_s``,
    as scipy's ``chirp(method='logarithmic')``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    f_s, f_end : float
        Start and end frequency [Hz], ``f_end != f_s``.
    t_end : float
        Sweep duration [s].

    Returns
    -------
    ndarray, shape (n,)
        Phase [rad].
    """
    t = np.asarray(t, dtype=float)
    log_ratio = np.log(f_end / f_s)
    return 2.0 * np.pi * f_s * t_end / log_ratio * np.expm1(log_ratio * t / t_end)


def log_sweep_frequency(t, f_s, f_end, t_end):
    """Instantaneous frequency of :func:`log_sweep_phase`, ``f_s (f_end/f_s)**(t/t_end)``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    f_s, f_end : float
        Start and end frequency [Hz].
    t_end : float
        Sweep duration [s].

    Returns
    -------
    ndarray, shape (n,)
        Frequency [Hz].
    """
    t = np.asarray(t, dtype=float)
    return f_s * (f_end / f_s) ** (t / t_end)


def taper(t, duration, t_ramp):
    """Cycloidal C2 taper window and its first two time derivatives.

    Over ``[0, t_ramp]`` the window rises as ``s - sin(2 pi s) / (2 pi)`` with
    ``s = t / t_ramp`` (value, slope and curvature are 0 at ``s = 0`` and the slope and
    curvature are 0 at ``s = 1``); it is 1 in the middle, falls symmetrically over
    ``[duration - t_ramp, duration]`` and is 0 outside ``[0, duration]``. With
    ``t_ramp = 0`` it is a rectangular window (derivatives 0).

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    duration : float
        Length of the window [s], > 0.
    t_ramp : float
        Length of each ramp [s], ``0 <= t_ramp <= duration / 2``.

    Returns
    -------
    w : ndarray, shape (n,)
        Window value [-].
    dw : ndarray, shape (n,)
        dw/dt [1/s].
    d2w : ndarray, shape (n,)
        d2w/dt2 [1/s^2].
    """
    check_positive("duration", duration)
    check_non_negative("t_ramp", t_ramp)
    if t_ramp > duration / 2.0:
        fail("t_ramp", t_ramp, f"must be <= duration / 2 = {duration / 2.0:g} s")
    t = np.asarray(t, dtype=float)
    inside = (t >= 0.0) & (t <= duration)
    w = inside.astype(float)
    dw = np.zeros_like(t)
    d2w = np.zeros_like(t)
    if t_ramp == 0.0:
        return w, dw, d2w
    for start, sign in ((0.0, 1.0), (duration, -1.0)):
        s = sign * (t - start) / t_ramp
        ramp = (s >= 0.0) & (s < 1.0)
        s = s[ramp]
        w[ramp] = s - np.sin(2.0 * np.pi * s) / (2.0 * np.pi)
        dw[ramp] = sign * (1.0 - np.cos(2.0 * np.pi * s)) / t_ramp
        d2w[ramp] = 2.0 * np.pi * np.sin(2.0 * np.pi * s) / t_ramp**2
    return w, dw, d2w


# ------------------------------------------------------------------ public generators


def linear_sweep(f_s, f_end, t_end, dt, amplitude, *, amplitude_kind="displacement",
                 t_ramp=0.0, t_tail=0.0):
    """Linear swept sine of the paper (Eq. 7), tapered, with a ring-down tail.

    Parameters
    ----------
    f_s : float
        Start frequency [Hz], > 0.
    f_end : float
        End frequency [Hz], ``f_s < f_end < 1 / (2 dt)``.
    t_end : float
        Sweep duration [s], > 0.
    dt : float
        Sample interval [s], > 0.
    amplitude : float
        Displacement amplitude [m or rad] or acceleration amplitude [m/s^2 or rad/s^2],
        finite and > 0.
    amplitude_kind : {'displacement', 'acceleration'}
        Meaning of `amplitude`. For 'acceleration' the displacement amplitude follows
        ``amplitude / (2 pi f(t))**2``; the acceleration amplitude then equals
        `amplitude` up to terms of order of the relative sweep rate.
    t_ramp : float
        Length of the C2 taper at each end [s], ``0 <= t_ramp <= t_end / 2``. The paper's
        signal is ``t_ramp = 0`` (velocity jumps at both ends).
    t_tail : float
        Length of the zero ring-down tail after the sweep [s], >= 0.

    Returns
    -------
    Excitation
        Samples at ``k dt`` for ``0 <= k dt <= t_end + t_tail``.
    """
    _check_sweep(f_s, f_end, t_end, dt, amplitude, amplitude_kind, t_ramp, t_tail)
    t = _time_grid(t_end + t_tail, dt)
    active = t <= t_end
    ta = t[active]
    rate = (f_end - f_s) / t_end
    phase = chirp_phase(ta, f_s, f_end, t_end)
    f = chirp_frequency(ta, f_s, f_end, t_end)
    return _sweep_excitation(t, active, phase, f, np.full_like(ta, rate),
                             np.zeros_like(ta), amplitude, amplitude_kind,
                             taper(ta, t_end, t_ramp))


def log_sweep(f_s, f_end, t_end, dt, amplitude, *, amplitude_kind="displacement",
              t_ramp=0.0, t_tail=0.0):
    """Logarithmic (exponential) swept sine, tapered, with a ring-down tail.

    The frequency is ``f_s (f_end / f_s)**(t / t_end)``: equal time per octave.

    Parameters
    ----------
    f_s : float
        Start frequency [Hz], > 0.
    f_end : float
        End frequency [Hz], ``f_s < f_end < 1 / (2 dt)``.
    t_end : float
        Sweep duration [s], > 0.
    dt : float
        Sample interval [s], > 0.
    amplitude : float
        Displacement amplitude [m or rad] or acceleration amplitude [m/s^2 or rad/s^2],
        finite and > 0.
    amplitude_kind : {'displacement', 'acceleration'}
        Meaning of `amplitude`, as in :func:`linear_sweep`.
    t_ramp : float
        Length of the C2 taper at each end [s], ``0 <= t_ramp <= t_end / 2``.
    t_tail : float
        Length of the zero ring-down tail after the sweep [s], >= 0.

    Returns
    -------
    Excitation
        Samples at ``k dt`` for ``0 <= k dt <= t_end + t_tail``.
    """
    _check_sweep(f_s, f_end, t_end, dt, amplitude, amplitude_kind, t_ramp, t_tail)
    t = _time_grid(t_end + t_tail, dt)
    active = t <= t_end
    ta = t[active]
    log_rate = np.log(f_end / f_s) / t_end
    phase = log_sweep_phase(ta, f_s, f_end, t_end)
    f = log_sweep_frequency(ta, f_s, f_end, t_end)
    return _sweep_excitation(t, active, phase, f, f * log_rate, f * log_rate**2,
                             amplitude, amplitude_kind, taper(ta, t_end, t_ramp))


def smoothstep(s):
    """Quintic smoothstep ``S(s) = 10 s^3 - 15 s^4 + 6 s^5`` on [0, 1], its integral and derivatives.

    ``S`` rises from 0 to 1 with ``S' = S'' = 0`` at both ends (C2), so a frequency law
    ``f_a + (f_b - f_a) S`` leaves the acceleration of the sine continuous.

    Parameters
    ----------
    s : array_like, shape (n,)
        Normalised time, in [0, 1].

    Returns
    -------
    S, integral, dS, d2S : ndarray, shape (n,)
        ``S(s)``, ``int_0^s S(u) du = s^6 - 3 s^5 + 5 s^4 / 2``, ``dS/ds``, ``d2S/ds2``.
    """
    s = np.asarray(s, dtype=float)
    return (s**3 * (10.0 - 15.0 * s + 6.0 * s**2),
            s**4 * (2.5 - 3.0 * s + s**2),
            30.0 * s**2 * (1.0 - s) ** 2,
            60.0 * s * (1.0 - s) * (1.0 - 2.0 * s))


class ContinuousSine:
    """A phase-continuous sine produced block by block on a sample grid, ``k dt`` unless
    :meth:`resample` changes the interval.

    The frequency either dwells (:meth:`dwell`) or moves to a new value along
    :func:`smoothstep` (:meth:`glide`); the phase never jumps, and the displacement
    amplitude is constant (or ``amplitude / (2 pi f(t))**2`` for an acceleration amplitude).
    The signal starts at rest at ``t = 0`` with the C2 taper of :func:`taper` over `ramp_s`.
    Block boundaries are exact times; a block holds the grid samples in ``[start, end)``.
    This is the signal of a stepped sine (:mod:`harness.stepped`), whose dwell may be
    decided while it runs.

    Parameters
    ----------
    frequency : float
        Initial frequency [Hz], > 0 and below ``1 / (2 dt)``.
    dt : float
        Sample interval [s], > 0.
    amplitude : float
        Displacement [m or rad] or acceleration amplitude [m/s^2 or rad/s^2], finite, > 0.
    amplitude_kind : {'displacement', 'acceleration'}
        Meaning of `amplitude`.
    ramp_s : float
        Length of the start taper [s], >= 0.
    """

    def __init__(self, frequency, dt, amplitude, amplitude_kind="displacement", ramp_s=0.0):
        check_positive("frequency", frequency)
        check_positive("dt", dt)
        check_below_nyquist("frequency", frequency, dt)
        check_positive("amplitude", amplitude)
        check_choice("amplitude_kind", amplitude_kind, AMPLITUDE_KINDS)
        check_non_negative("ramp_s", ramp_s)
        self.dt, self.amplitude, self.amplitude_kind, self.ramp_s = dt, amplitude, amplitude_kind, ramp_s
        self.frequency = float(frequency)
        self.time = 0.0  # exact start time of the next block [s]
        self.phase = 0.0  # phase at self.time [rad]
        self.n_samples = 0  # grid samples produced so far
        self._origin = (0.0, 0)  # (time [s], index) of the grid's origin: sample k at t0 + (k - k0) dt

    def resample(self, dt):
        """Sample every `dt` [s] (> 0, the current frequency below ``1 / (2 dt)``) from the next
        sample on, which keeps its time; unchanged if `dt` is the current interval."""
        check_positive("dt", dt)
        check_below_nyquist("frequency", self.frequency, dt)
        if dt != self.dt:
            t0, k0 = self._origin
            self._origin = (t0 + self.dt * (self.n_samples - k0), self.n_samples)
            self.dt = dt

    def dwell(self, duration):
        """The next `duration` [s] at the current frequency (:class:`Excitation`)."""
        return self.glide(self.frequency, duration)

    def glide(self, frequency, duration):
        """The next `duration` [s], the frequency moving to `frequency` [Hz] along
        :func:`smoothstep` (:class:`Excitation` with absolute times)."""
        check_positive("frequency", frequency)
        check_below_nyquist("frequency", frequency, self.dt)
        check_positive("duration", duration)
        end = self.time + duration
        t0, k0 = self._origin
        n_end = max(k0 + int(np.ceil((end - t0) / self.dt - 1e-9)), self.n_samples)
        t = t0 + self.dt * (np.arange(self.n_samples, n_end) - k0)
        f_a, jump = self.frequency, frequency - self.frequency
        step, integral, dstep, d2step = smoothstep((t - self.time) / duration)
        f = f_a + jump * step
        phase = self.phase + 2.0 * np.pi * (f_a * (t - self.time) + jump * duration * integral)
        if self.ramp_s > 0.0:  # the start taper, flat after ramp_s
            window = taper(np.minimum(t, self.ramp_s), 2.0 * self.ramp_s, self.ramp_s)
        else:
            window = (np.ones_like(t), np.zeros_like(t), np.zeros_like(t))
        block = _sweep_excitation(t, np.ones(t.size, dtype=bool), phase, f, jump * dstep / duration,
                                  jump * d2step / duration**2, self.amplitude, self.amplitude_kind,
                                  window)
        self.time, self.n_samples = end, n_end
        self.phase += 2.0 * np.pi * duration * (f_a + 0.5 * jump)
        self.frequency = float(frequency)
        return block


def concatenate(blocks):
    """One :class:`Excitation` from consecutive blocks (e.g. of :class:`ContinuousSine`)."""
    return Excitation(*(np.concatenate([getattr(b, name) for b in blocks])
                        for name in ("time", "displacement", "velocity", "acceleration", "frequency")))


# ------------------------------------------------------------------------- checks


def check_below_nyquist(name, frequency, dt):
    """Raise :class:`~mgsp_core.validation.InputError` unless ``frequency < 1 / (2 dt)``.

    Parameters
    ----------
    name : str
        The field checked.
    frequency : float
        Its value [Hz].
    dt : float
        Sample interval [s], > 0.
    """
    nyquist = 0.5 / dt
    if not frequency < nyquist:
        fail(name, frequency, f"must be below the Nyquist frequency 1/(2 dt) = {nyquist:g} Hz of "
                              f"dt = {dt:g} s")


# ------------------------------------------------------------------------ internals


def _time_grid(t_stop, dt):
    """Uniform samples ``k dt`` covering ``[0, t_stop]`` [s], shape (n,)."""
    n = int(np.floor(t_stop / dt * (1.0 + 1e-12))) + 1
    return dt * np.arange(n)


def _modulated_sine(phase, dphase, d2phase, env, denv, d2env):
    """``x = E sin(phi)`` and its exact first and second time derivatives.

    Parameters
    ----------
    phase, dphase, d2phase : ndarray or float
        phi [rad], dphi/dt [rad/s], d2phi/dt2 [rad/s^2].
    env, denv, d2env : ndarray or float
        E [m or rad], dE/dt [per s], d2E/dt2 [per s^2].

    Returns
    -------
    x, v, a : ndarray
        Displacement, velocity, acceleration.
    """
    s, c = np.sin(phase), np.cos(phase)
    x = env * s
    v = denv * s + env * dphase * c
    a = (d2env - env * dphase**2) * s + (2.0 * denv * dphase + env * d2phase) * c
    return x, v, a


def _amplitude_law(f, df, d2f, amplitude, amplitude_kind):
    """Displacement amplitude A(t) and its two time derivatives for a sweep.

    Parameters
    ----------
    f, df, d2f : ndarray, shape (n,)
        Instantaneous frequency [Hz] and its first two time derivatives [Hz/s, Hz/s^2].
    amplitude : float
        Displacement or acceleration amplitude.
    amplitude_kind : {'displacement', 'acceleration'}

    Returns
    -------
    A, dA, d2A : ndarray, shape (n,)
    """
    if amplitude_kind == "displacement":
        return np.full_like(f, amplitude), np.zeros_like(f), np.zeros_like(f)
    c = amplitude / (2.0 * np.pi) ** 2
    return (c / f**2, -2.0 * c * df / f**3,
            c * (6.0 * df**2 / f**4 - 2.0 * d2f / f**3))


def _sweep_excitation(t, active, phase, f, df, d2f, amplitude, amplitude_kind, window):
    """Assemble a sweep from its phase law, amplitude law and taper on ``t[active]``."""
    amp, damp, d2amp = _amplitude_law(f, df, d2f, amplitude, amplitude_kind)
    w, dw, d2w = window
    env = amp * w
    denv = damp * w + amp * dw
    d2env = d2amp * w + 2.0 * damp * dw + amp * d2w
    xa, va, aa = _modulated_sine(phase, 2.0 * np.pi * f, 2.0 * np.pi * df,
                                 env, denv, d2env)
    x, v, a, freq = (np.zeros_like(t) for _ in range(4))
    x[active], v[active], a[active], freq[active] = xa, va, aa, f
    return Excitation(t, x, v, a, freq)


def _check_sweep(f_s, f_end, t_end, dt, amplitude, amplitude_kind, t_ramp, t_tail):
    """Validate the arguments shared by the sweeps (see :func:`linear_sweep`)."""
    check_positive("f_s", f_s)
    check_positive("f_end", f_end)
    if not f_end > f_s:
        fail("f_end", f_end, f"must be > f_s = {f_s:g} Hz")
    check_positive("t_end", t_end)
    check_positive("dt", dt)
    check_below_nyquist("f_end", f_end, dt)
    check_positive("amplitude", amplitude)
    check_choice("amplitude_kind", amplitude_kind, AMPLITUDE_KINDS)
    check_non_negative("t_ramp", t_ramp)
    if t_ramp > t_end / 2.0:
        fail("t_ramp", t_ramp, f"must be <= t_end / 2 = {t_end / 2.0:g} s")
    check_non_negative("t_tail", t_tail)

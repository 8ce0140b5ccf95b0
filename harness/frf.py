"""FRF estimation from time records (pure compute, no I/O).

* :func:`estimate_frf` -- Welch H1 = Pxy / Pxx or H2 = Pyy / Pyx with MATLAB
  ``tfestimate`` defaults (:class:`WelchSettings`), and the coherence.
* :func:`transmissibility` -- the paper's transmissibility: the FRF between output and
  input records of the same kind (displacement over displacement, rad over rad).
* :func:`fundamental`, :func:`stepped_sine_frf` -- amplitude and phase of the
  fundamental in each measure window of a stepped sine, and the FRF at the steps;
  :func:`ringing_lines` -- the strongest other spectral lines of a step (modes ringing on
  after the glide), which both can fit beside the fundamental.
* :func:`find_frf_peaks` -- peaks of ``|H|`` with optional parabolic interpolation.
* :func:`modal_parameters` -- natural frequency and damping ratio per peak from the
  LSCF poles of the ``sdypy-EMA`` package (imported on first use).

Cross-spectrum convention: ``Pxy = E[conj(X) Y]`` (scipy's ``csd(x, y)``), so
``H1 = Pxy / Pxx`` and ``H2 = Pyy / conj(Pxy)``; the coherence
``|Pxy|**2 / (Pxx Pyy)`` equals ``H1 / H2``.
"""

import contextlib
import io
from dataclasses import dataclass, replace

import numpy as np
from scipy import fft, signal

ESTIMATORS = ("H1", "H2")
RECORD_KINDS = ("displacement", "velocity", "acceleration")


@dataclass(frozen=True)
class WelchSettings:
    """Welch segment averaging settings; the defaults are MATLAB ``tfestimate``'s.

    MATLAB's default is a Hamming window long enough for 8 segments at 50 % overlap,
    built by ``hamming(L)``, which is the *symmetric* Hamming window; scipy's
    ``get_window('hamming', L)`` is the *periodic* one. ``symmetric_window=True``
    therefore reproduces MATLAB; set it to False for scipy's periodic window.

    Attributes
    ----------
    window : str or tuple
        Window name (or ``(name, parameter)``) for ``scipy.signal.get_window``.
    symmetric_window : bool
        Symmetric (True, MATLAB's default) or periodic (False) window.
    n_segments : int
        Number of segments the record is split into when `nperseg` is None.
    nperseg : int or None
        Segment length [samples]; None: ``floor(n / (1 + (n_segments - 1)(1 - overlap)))``,
        which is MATLAB's ``fix(n / 4.5)`` for the defaults.
    overlap : float
        Overlap fraction of consecutive segments, ``0 <= overlap < 1``;
        ``noverlap = floor(overlap * nperseg)``.
    nfft : int or None
        FFT length [samples]; None: ``max(256, 2**ceil(log2(nperseg)))``.
    detrend : False or {'constant', 'linear'}
        Per-segment detrending passed to scipy (False: none, as MATLAB).
    """

    window: str | tuple = "hamming"
    symmetric_window: bool = True
    n_segments: int = 8
    nperseg: int | None = None
    overlap: float = 0.5
    nfft: int | None = None
    detrend: bool | str = False

    def resolved(self, n_samples):
        """Copy with `nperseg` and `nfft` filled in for a record of `n_samples` samples.

        Parameters
        ----------
        n_samples : int
            Record length [samples].

        Returns
        -------
        WelchSettings
        """
        if not 0.0 <= self.overlap < 1.0:
            raise ValueError(f"overlap must be in [0, 1), got {self.overlap!r}")
        if self.nperseg is None:
            if not (isinstance(self.n_segments, (int, np.integer)) and self.n_segments >= 1):
                raise ValueError(f"n_segments must be an integer >= 1, "
                                 f"got {self.n_segments!r}")
            nperseg = int(n_samples // (1.0 + (self.n_segments - 1) * (1.0 - self.overlap)))
        else:
            nperseg = self.nperseg
        if not (isinstance(nperseg, (int, np.integer)) and 2 <= nperseg <= n_samples):
            raise ValueError(f"nperseg must be an integer in [2, {n_samples}] (the record "
                             f"length), got {nperseg!r}")
        nfft = self.nfft if self.nfft is not None else max(
            256, 1 << int(np.ceil(np.log2(nperseg))))
        if not (isinstance(nfft, (int, np.integer)) and nfft >= nperseg):
            raise ValueError(f"nfft must be an integer >= nperseg = {nperseg}, "
                             f"got {nfft!r}")
        return replace(self, nperseg=int(nperseg), nfft=int(nfft))

    @property
    def noverlap(self):
        """Overlap [samples] of a resolved setting, ``floor(overlap * nperseg)``."""
        return int(np.floor(self.overlap * self.nperseg))

    def window_array(self):
        """Window samples of a resolved setting, shape (nperseg,)."""
        return signal.get_window(self.window, self.nperseg,
                                 fftbins=not self.symmetric_window)


@dataclass(frozen=True)
class FrfEstimate:
    """Spectral FRF estimate.

    Attributes
    ----------
    frequency : ndarray, shape (n_f,)
        Frequency [Hz], ``0 .. 1 / (2 dt)`` in steps of ``1 / (nfft dt)``.
    H : ndarray of complex, shape (n_f,) or (n_out, n_f)
        FRF [output unit / input unit].
    coherence : ndarray, shape like `H`
        Ordinary coherence ``|Pxy|**2 / (Pxx Pyy)`` [-], in [0, 1]; identically 1 for a
        single segment. Bins without input or output power give nan (and `H` nan or
        inf there).
    estimator : {'H1', 'H2'}
    settings : WelchSettings
        Resolved settings (``nperseg`` and ``nfft`` filled in).
    quantity : str
        What `H` relates, e.g. ``'displacement/displacement'``; ``'output/input'`` when
        not stated.
    """

    frequency: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    estimator: str
    settings: WelchSettings
    quantity: str = "output/input"


@dataclass(frozen=True)
class SteppedSineFrf:
    """FRF at the steps of a stepped sine.

    Attributes
    ----------
    frequency : ndarray, shape (n_steps,)
        Step frequency [Hz].
    H : ndarray of complex, shape (n_steps,) or (n_out, n_steps)
        Ratio of output to input fundamental phasors.
    input_phasor : ndarray of complex, shape (n_steps,)
        Input fundamental ``Z`` with ``x ~ Im(Z exp(i 2 pi f t))`` [input unit].
    output_phasor : ndarray of complex, shape like `H`
        Output fundamental, same convention [output unit].
    output_distortion : ndarray, shape like `H`
        RMS of the output's fit residual over RMS of its fundamental [-]: 0 for a pure
        sine, larger with harmonics, noise or an unsettled transient.
    """

    frequency: np.ndarray
    H: np.ndarray
    input_phasor: np.ndarray
    output_phasor: np.ndarray
    output_distortion: np.ndarray


@dataclass(frozen=True)
class FrfPeaks:
    """Peaks of an FRF magnitude.

    Attributes
    ----------
    index : ndarray of int, shape (n_peaks,)
        Bin of each peak.
    frequency : ndarray, shape (n_peaks,)
        Peak frequency [Hz] (interpolated if requested).
    magnitude : ndarray, shape (n_peaks,)
        Peak ``|H|`` [output unit / input unit] (interpolated if requested).
    """

    index: np.ndarray
    frequency: np.ndarray
    magnitude: np.ndarray


@dataclass(frozen=True)
class ModalParameters:
    """Natural frequencies and damping ratios identified from an FRF.

    Attributes
    ----------
    natural_frequency : ndarray, shape (n_modes,)
        Undamped natural frequency [Hz].
    damping_ratio : ndarray, shape (n_modes,)
        Viscous damping ratio [-].
    """

    natural_frequency: np.ndarray
    damping_ratio: np.ndarray


# ------------------------------------------------------------------- Welch estimates


def estimate_frf(x, y, dt, settings=WelchSettings(), estimator="H1"):
    """Welch estimate of the FRF from input `x` to output(s) `y`.

    Parameters
    ----------
    x : array_like, shape (n,)
        Input record, sampled every `dt` [input unit].
    y : array_like, shape (n,) or (n_out, n)
        Output record(s) on the same samples [output unit].
    dt : float
        Sample interval [s], > 0.
    settings : WelchSettings
        Segmenting and windowing; the default is MATLAB ``tfestimate``'s.
    estimator : {'H1', 'H2'}
        ``H1 = Pxy / Pxx`` (unbiased by output noise) or ``H2 = Pyy / conj(Pxy)``
        (unbiased by input noise).

    Returns
    -------
    FrfEstimate
    """
    x, y = _check_records(x, y, dt)
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
    settings = settings.resolved(x.size)
    kwargs = dict(fs=1.0 / dt, window=settings.window_array(), nperseg=settings.nperseg,
                  noverlap=settings.noverlap, nfft=settings.nfft,
                  detrend=settings.detrend, axis=-1)
    frequency, pxy = signal.csd(x, y, **kwargs)
    _, pxx = signal.welch(x, **kwargs)
    _, pyy = signal.welch(y, **kwargs)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = pxy / pxx if estimator == "H1" else pyy / np.conj(pxy)
        coherence = np.abs(pxy) ** 2 / (pxx * pyy)
    return FrfEstimate(frequency, h, coherence, estimator, settings)


def transmissibility(base, response, dt, kind="displacement", settings=WelchSettings(),
                     estimator="H1"):
    """Transmissibility as in the paper: response over base motion of the same kind.

    For a linear system the ratio is the same whether both records are displacements,
    velocities or accelerations (each is the other times the same ``(i omega)**p``), so
    any consistent pair gives the paper's displacement/displacement (or rad/rad) FRF.

    Parameters
    ----------
    base : array_like, shape (n,)
        Base motion [m or rad, or their rates].
    response : array_like, shape (n,) or (n_out, n)
        Response motion(s) of the same kind and unit as `base`.
    dt : float
        Sample interval [s], > 0.
    kind : {'displacement', 'velocity', 'acceleration'}
        What both records are; recorded in the result's `quantity`.
    settings : WelchSettings
        As in :func:`estimate_frf`.
    estimator : {'H1', 'H2'}
        As in :func:`estimate_frf`.

    Returns
    -------
    FrfEstimate
        With ``quantity == f'{kind}/{kind}'``; ``H`` is dimensionless.
    """
    if kind not in RECORD_KINDS:
        raise ValueError(f"kind must be one of {RECORD_KINDS}, got {kind!r}")
    estimate = estimate_frf(base, response, dt, settings, estimator)
    return replace(estimate, quantity=f"{kind}/{kind}")


# ------------------------------------------------------------------------ stepped sine


def fundamental(t, record, frequency, lines=()):
    """Least-squares fundamental of `record` at a known frequency.

    Fits ``a sin(omega t) + b cos(omega t) + c`` with ``omega = 2 pi frequency`` and
    returns the phasor ``Z = a + i b``, so that the fundamental is
    ``Im(Z exp(i omega t)) = |Z| sin(omega t + angle(Z))``. The fit is exact for a
    sinusoid plus offset over any window length; harmonics are rejected exactly when
    the window holds an integer number of cycles. With `lines`, a sinusoid at each of their
    frequencies whose amplitude may change linearly over the window is fitted too, so that
    modes ringing on there, decaying, do not leak into the fundamental; the fit is then
    exact for the sinusoids (the lines' amplitudes linear in time) plus offset.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s] (absolute, so that phasors of different records compare).
    record : array_like, shape (n,) or (n_out, n)
        Signal(s) on those samples.
    frequency : float
        Known frequency [Hz], > 0.
    lines : array_like, shape (n_lines,), optional
        Frequencies of further lines fitted with it [Hz], each > 0 and not `frequency`; nan
        entries are ignored. Needs n >= 4 + 4 n_lines samples.

    Returns
    -------
    phasor : complex or ndarray of complex, shape () or (n_out,)
        Fundamental ``a + i b`` [record unit].
    residual_rms : float or ndarray, shape () or (n_out,)
        RMS of the fit residual [record unit].
    """
    t = np.asarray(t, dtype=float)
    record = np.asarray(record, dtype=float)
    if not (np.isfinite(frequency) and frequency > 0):
        raise ValueError(f"frequency must be a finite number > 0 Hz, got {frequency!r}")
    if t.ndim != 1 or record.shape[-1] != t.size or t.size < 4:
        raise ValueError(f"record must have shape (n,) or (n_out, n) with n = t.size >= 4, "
                         f"got record {record.shape} and t {t.shape}")
    lines = np.asarray(lines, dtype=float).reshape(-1)
    lines = lines[~np.isnan(lines)]
    if not (np.all(np.isfinite(lines) & (lines > 0) & (lines != frequency)) and t.size >= 4 + 4 * lines.size):
        raise ValueError(f"lines must be finite numbers > 0 Hz other than frequency = {frequency!r} Hz "
                         f"(and n >= 4 + 4 n_lines samples), got {lines.tolist()!r}")
    coef, basis = _sine_fit(t, record, (frequency,), lines)
    residual_rms = np.sqrt(np.mean((record.T - basis @ coef) ** 2, axis=0))
    # Shift the phase reference from t[0] back to t = 0.
    phasor = (coef[0] + 1j * coef[1]) * np.exp(-2j * np.pi * frequency * t[0])
    return phasor, residual_rms


def ringing_lines(t, record, frequency, separation_hz, lowest_hz, count, known=()):
    """The strongest spectral lines of `record` other than its fundamental that can be fitted.

    The lines `known` come first. The fundamental at `frequency` (and an offset) and the lines
    found so far are removed by least squares (:func:`fundamental`); the largest local maximum
    of the rest's Hann-windowed power spectrum (summed over the rows, zero-padded to at least
    four times the record, refined by the parabola through the logarithm of its bin and its
    neighbours), at or above `lowest_hz` and at least `separation_hz` from every line found,
    is the next line, up to `count` lines. The search ends early where that maximum lies
    within `separation_hz` of `frequency`: it cannot be told from the fundamental in a window.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s], uniform, n >= 8.
    record : array_like, shape (n,) or (n_out, n)
        Signal(s) of one unit on those samples.
    frequency : float
        The fundamental's frequency [Hz], > 0.
    separation_hz : float
        Least distance of a line from `frequency` and from another line [Hz], > 0.
    lowest_hz : float
        Lowest frequency of a line [Hz], >= 0.
    count : int
        Most lines, >= 0.
    known : array_like, optional
        Lines already found [Hz] (nan ignored), at most `count`: taken as found, not searched.

    Returns
    -------
    ndarray, shape (count,)
        The lines' frequencies [Hz]: `known`, then the others in the order found, nan-padded.
    """
    t = np.asarray(t, dtype=float)
    record = np.atleast_2d(np.asarray(record, dtype=float))
    if t.ndim != 1 or record.shape[-1] != t.size or t.size < 8:
        raise ValueError(f"record must have shape (n,) or (n_out, n) with n = t.size >= 8, "
                         f"got record {record.shape} and t {t.shape}")
    if not (np.isfinite(separation_hz) and separation_hz > 0 and np.isfinite(lowest_hz) and lowest_hz >= 0):
        raise ValueError(f"separation_hz must be > 0 and lowest_hz >= 0 Hz, got {separation_hz!r} and "
                         f"{lowest_hz!r}")
    n = fft.next_fast_len(4 * t.size, real=True)
    bins = fft.rfftfreq(n, t[1] - t[0])
    window = signal.windows.hann(t.size, sym=False)
    known = np.asarray(known, dtype=float).ravel()
    known = known[np.isfinite(known)]
    if known.size > count:
        raise ValueError(f"known holds {known.size} lines, more than count = {count}")
    lines = np.full(count, np.nan)
    lines[:known.size] = known
    for j in range(known.size, count):
        coef, basis = _sine_fit(t, record, (frequency,), lines[:j])
        power = (np.abs(fft.rfft((record.T - basis @ coef).T * window, n)) ** 2).sum(axis=0)
        k = np.arange(1, power.size - 1)
        free = (bins[k] >= lowest_hz) & np.all(np.abs(bins[k, None] - lines[None, :j]) >= separation_hz, axis=1)
        peaks = k[(power[k] > power[k - 1]) & (power[k] >= power[k + 1]) & free]
        if peaks.size == 0:
            break
        k = peaks[np.argmax(power[peaks])]
        left, mid, right = np.log(power[k - 1:k + 2] + np.finfo(float).tiny)
        curvature = left - 2 * mid + right
        line = bins[k] + (0.5 * (left - right) / curvature if curvature < 0 else 0.0) * (bins[1] - bins[0])
        if abs(line - frequency) < separation_hz:
            break
        lines[j] = line
    return lines


def stepped_sine_frf(t, x, y, step_frequency, measure_slices, lines=None):
    """FRF at each step of a stepped sine from its measure windows.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    x : array_like, shape (n,)
        Input record [input unit].
    y : array_like, shape (n,) or (n_out, n)
        Output record(s) [output unit].
    step_frequency : array_like, shape (n_steps,)
        Step frequencies [Hz] (``SteppedSine.step_frequency``).
    measure_slices : array_like of int, shape (n_steps, 2)
        ``[start, stop)`` sample indices of each measure window
        (``SteppedSine.measure_slices``).
    lines : array_like, shape (n_steps, n_lines), optional
        Further lines fitted with each step's fundamental [Hz] (:func:`fundamental`), nan
        where none (``SteppedRecord.lines_hz``); None: none at any step.

    Returns
    -------
    SteppedSineFrf
    """
    t = np.asarray(t, dtype=float)
    x, y = _check_records(x, y, t[1] - t[0] if t.size > 1 else 0.0)
    step_frequency = np.asarray(step_frequency, dtype=float)
    measure_slices = np.asarray(measure_slices, dtype=int)
    if measure_slices.shape != (step_frequency.size, 2):
        raise ValueError(f"measure_slices must have shape (n_steps, 2) = "
                         f"({step_frequency.size}, 2), got {measure_slices.shape}")
    lines = np.empty((step_frequency.size, 0)) if lines is None else np.asarray(lines, dtype=float)
    if lines.ndim != 2 or lines.shape[0] != step_frequency.size:
        raise ValueError(f"lines must have shape (n_steps, n_lines) with n_steps = {step_frequency.size}, "
                         f"got {lines.shape}")
    zx, zy, distortion = [], [], []
    for f, (start, stop), g in zip(step_frequency, measure_slices, lines):
        px, _ = fundamental(t[start:stop], x[start:stop], f, g)
        py, ry = fundamental(t[start:stop], y[..., start:stop], f, g)
        zx.append(px)
        zy.append(py)
        distortion.append(ry / (np.abs(py) / np.sqrt(2.0)))
    zx, zy = np.array(zx), np.moveaxis(np.array(zy), 0, -1)
    distortion = np.moveaxis(np.array(distortion), 0, -1)
    return SteppedSineFrf(step_frequency, zy / zx, zx, zy, distortion)


# ------------------------------------------------------------------ peaks and modes


def find_frf_peaks(frequency, H, prominence_db=3.0, interpolate=True):
    """Peaks of ``|H|`` by ``scipy.signal.find_peaks`` on the magnitude in dB.

    Parameters
    ----------
    frequency : array_like, shape (n_f,)
        Frequency [Hz], increasing.
    H : array_like of complex, shape (n_f,)
        FRF.
    prominence_db : float
        Minimum prominence of a peak [dB of ``|H|``], > 0.
    interpolate : bool
        Refine each peak by the vertex of the parabola through the three bins around it
        in ``(frequency, 20 log10 |H|)``.

    Returns
    -------
    FrfPeaks

    Notes
    -----
    Pass only the band where the FRF is meaningful (input power present, coherence
    high): where the input has no power the estimate is noise with many dB-prominent
    spikes.
    """
    frequency = np.asarray(frequency, dtype=float)
    H = np.asarray(H)
    if H.shape != frequency.shape or H.ndim != 1:
        raise ValueError(f"H must have the shape (n_f,) of frequency {frequency.shape}, "
                         f"got {H.shape}")
    if not prominence_db > 0:
        raise ValueError(f"prominence_db must be > 0 dB, got {prominence_db!r}")
    with np.errstate(divide="ignore"):
        level = 20.0 * np.log10(np.abs(H))
    index, _ = signal.find_peaks(level, prominence=prominence_db)
    if not interpolate:
        return FrfPeaks(index, frequency[index], np.abs(H[index]))
    peak_f, peak_db = np.empty(index.size), np.empty(index.size)
    for n, k in enumerate(index):
        a2, a1, a0 = np.polyfit(frequency[k - 1:k + 2], level[k - 1:k + 2], 2)
        peak_f[n] = -a1 / (2.0 * a2)
        peak_db[n] = a0 - a1**2 / (4.0 * a2)
    return FrfPeaks(index, peak_f, 10.0 ** (peak_db / 20.0))


#: lowest highest order of the LSCF sweep tried when higher ones are singular (order 2 fits no
#: pole pair reliably)
LSCF_MIN_ORDER = 4


def modal_parameters(frequency, H, approx_frequency, f_lower, f_upper,
                     frf_form="receptance", pol_order_high=30):
    """Natural frequency and damping per peak from sdypy-EMA's LSCF poles.

    Runs ``sdypy.EMA.Model.get_poles(method='lscf')`` on the band and picks, with
    ``select_closest_poles``, the stable pole nearest each approximate frequency
    (e.g. the output of :func:`find_frf_peaks`).

    Parameters
    ----------
    frequency : array_like, shape (n_f,)
        Uniformly spaced frequency [Hz], as from :func:`estimate_frf`.
    H : array_like of complex, shape (n_f,) or (n_out, n_f)
        FRF(s) sharing the poles.
    approx_frequency : array_like, shape (n_modes,)
        Approximate natural frequencies [Hz].
    f_lower, f_upper : float
        Band used for the fit [Hz], ``0 <= f_lower < f_upper``.
    frf_form : {'receptance', 'mobility', 'accelerance'}
        Kind of FRF, passed to sdypy-EMA (it matters for its residues, not the poles).
    pol_order_high : int
        Highest polynomial order of the LSCF stabilisation sweep (lowered in steps of two,
        down to :data:`LSCF_MIN_ORDER`, where the sweep's equations are singular).

    Returns
    -------
    ModalParameters
    """
    approx_frequency = np.atleast_1d(np.asarray(approx_frequency, dtype=float))
    if not (0.0 <= f_lower < f_upper):
        raise ValueError(f"f_lower and f_upper must satisfy 0 <= f_lower < f_upper, "
                         f"got f_lower = {f_lower!r} Hz, f_upper = {f_upper!r} Hz")
    if not np.all((approx_frequency > f_lower) & (approx_frequency < f_upper)):
        raise ValueError(f"approx_frequency must lie in (f_lower, f_upper) = "
                         f"({f_lower!r}, {f_upper!r}) Hz, got {approx_frequency!r}")
    if isinstance(pol_order_high, bool) or not isinstance(pol_order_high, (int, np.integer)) \
            or pol_order_high < LSCF_MIN_ORDER:
        raise ValueError(f"pol_order_high = {pol_order_high!r}: must be an integer >= {LSCF_MIN_ORDER}")
    try:
        from sdypy import EMA
    except ImportError as error:
        raise ImportError("modal_parameters needs the sdypy-EMA package "
                          "(pip install sdypy-EMA)") from error

    # An FRF without noise (a linear model's, or an exact record's) makes LSCF's normal
    # equations singular from some order on, which order depending on the rounding of the
    # machine's BLAS: the sweep is then run again two orders lower, down to LSCF_MIN_ORDER.
    for order in range(pol_order_high, LSCF_MIN_ORDER - 1, -2):
        model = EMA.Model(frf=np.atleast_2d(H), freq=np.asarray(frequency, dtype=float),
                          lower=f_lower, upper=f_upper, pol_order_high=order, frf_form=frf_form)
        try:
            model.get_poles(method="lscf", show_progress=False)
            break
        except np.linalg.LinAlgError:
            continue
    else:
        raise ValueError(f"pol_order_high = {pol_order_high!r}: LSCF's equations were singular at every "
                         f"highest order from it down to {LSCF_MIN_ORDER}; the FRF over "
                         f"{f_lower!r}-{f_upper!r} Hz holds no poles it can fit")
    # select_closest_poles moves each guess to the mean of the stable poles within +-f_window/2
    # of it, and its unstable entries are stored as 0 Hz: keep the window above 0 Hz and, with
    # several guesses, narrower than their spacing (else a strong neighbour's poles pull a
    # guess onto it). It also draws a tqdm bar on stderr unconditionally; keep that quiet.
    spacing = np.diff(np.sort(approx_frequency))
    f_window = min(50.0, approx_frequency.min(), *(spacing if spacing.size else ()))
    with contextlib.redirect_stderr(io.StringIO()):
        model.select_closest_poles(list(approx_frequency), f_window=f_window)
    return ModalParameters(np.asarray(model.nat_freq), np.asarray(model.nat_xi))


# ------------------------------------------------------------------------ internals


def _sine_fit(t, record, frequencies, lines):
    """Least-squares fit of `record` ((n,) or (n_out, n)) by sinusoids at `frequencies` [Hz],
    sinusoids at `lines` [Hz] whose amplitude may change linearly over the record (a decaying
    mode, to first order), and an offset: the coefficients (a_0, b_0, ..., c), the fundamental's
    first, and the basis (n, n_coefficients)."""
    columns = []
    for f in frequencies:
        omega_t = 2.0 * np.pi * f * (t - t[0])
        columns += [np.sin(omega_t), np.cos(omega_t)]
    for g in lines:
        omega_t = 2.0 * np.pi * g * (t - t[0])
        ramp = (t - t[0]) / (t[-1] - t[0]) - 0.5
        columns += [np.sin(omega_t), np.cos(omega_t), ramp * np.sin(omega_t), ramp * np.cos(omega_t)]
    basis = np.column_stack(columns + [np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, record.T, rcond=None)
    return coef, basis


def _check_records(x, y, dt):
    """Validate a record pair and the sample interval; return them as float arrays."""
    if not (np.isscalar(dt) and np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"x must have shape (n,), got {x.shape}")
    if y.ndim not in (1, 2) or y.shape[-1] != x.size:
        raise ValueError(f"y must have shape (n,) or (n_out, n) with n = {x.size}, "
                         f"got {y.shape}")
    return x, y

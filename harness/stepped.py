"""Stepped sine: one schedule of steps, with a fixed dwell or a dwell until the response is steady.

The base follows one phase-continuous sine (:class:`harness.excitation.ContinuousSine`). It
starts at rest (a C2 taper over the first step's first `ramp_cycles`); at each step frequency
it settles for `settle_cycles`, then measures windows of `measure_cycles` back to back; then
the frequency glides to the next step over `transition_s` (no phase jump, constant
amplitude), so each step starts from the steady state of its neighbour instead of from rest.
A :class:`DwellRule` says how many windows a step measures:

* a tolerance of 0 is the fixed dwell: one window per step. The signal does not depend on
  the response, so :func:`stepped_sine` makes it beforehand (for instance as an input table
  for ``fmpy.simulate_fmu``);
* a tolerance > 0 dwells until steady, which :func:`measure_stepped` decides while it drives
  the system. Each window gives the transmissibility of the judged outputs ``H_w``
  (least-squares fundamental of each output over that of the input,
  :func:`harness.frf.fundamental`). The first half of a step's windows counts as further
  settling; the step's estimate is the fit over the second half. The step is *settled*
  when, with at least four windows, both

  * the standard error of the second half's mean, ``std(H_w) / sqrt(n_half) / ||mean||``,
    is at most the tolerance (the particle damper's response fluctuates from window to
    window; this bounds the noise of the estimate), and
  * the means of the second half's own two halves differ by at most the tolerance (no
    transient left in the estimate: a decaying one makes them differ),

  and the dwell ends there or at the longest dwell allowed, whichever comes first.

  A glide leaves the lightly damped modes ringing at their own frequency, and within a step
  the ringing decays only at their rate; fitted by the fundamental alone, it reads as
  window-to-window noise. So with a tolerance > 0, after each window the step's largest
  other spectral lines, up to `RINGING_LINES` (:func:`harness.frf.ringing_lines`, over the
  judged outputs from the step's start), are fitted beside the fundamental in every window
  of the step (``SteppedRecord.window_lines_hz``), as long as each lies at least
  `LINE_SEPARATION_CYCLES` cycles per window from the step frequency and from the others,
  and at least one cycle per window above 0 Hz; the search ends at the first line that lies
  closer to the step frequency: it cannot be told apart from the fundamental in a window (at
  a resonant step, none is fitted).

  The step's estimate, over its second half of windows, is longer than a window and can tell
  apart lines that a window cannot: a glide sets several lightly damped modes ringing a few
  Hz apart (the suspension's six). So once a step whose windows fitted a line has ended
  (something rings beside the fundamental: a mode after a glide, or a harmonic of a bouncing
  bed), its further lines, up to
  `ESTIMATE_LINES` with the windows' (found over the whole step: where they lie is better
  known), are searched over the estimate's samples by the same rule in cycles per estimate
  instead of per window, and all are fitted beside the fundamental in its estimate
  (``SteppedRecord.lines_hz``). A step whose windows fitted none fits none in its estimate
  either: such are the resonant steps of a loose bed, where what lies beside the fundamental
  is the particles' noise rather than a ringing mode (searched for all the same, it moved
  Z/Z at 25 % fill by up to 0.8 %, not shown better). The dwell and the windows are as
  before: the system's record does not change, only what is read from it.

  Such a line keeps a step from settling where a lightly damped mode lies just beside it
  (the structure's 99.3 Hz mode beside the 100 Hz step). So a step that has not settled after
  the least four windows, and beside which one of the previous step's lines lies too close to
  be fitted, measures from then on in windows of m of its own, m the fewest that put that
  line `SEPARATING_MARGIN` times `LINE_SEPARATION_CYCLES` cycles per window away (the windows
  so far merged into the first of them), if four of them fit in the longest dwell; the line
  is then found and fitted like any other. A step that settles in its least four windows
  is measured as without this.

Both run the same schedule of glides, settle dwells and measure windows: with a tolerance
of 0, :func:`measure_stepped` plays exactly the signal of :func:`stepped_sine`.

With a :class:`PeakRefinement`, :func:`measure_stepped` adds steps where the response
peaks: after each step, every interior local maximum of one output's ``|H|`` (among the
steps so far, at least `peak_fraction` of the largest) whose neighbouring steps lie more
than `resolution_hz` away gets a step on its wider side: at `resolution_hz` from the
maximum where the vertex of the parabola through ``1 / |H|^2`` of the maximum and its two
neighbours (exact for a lightly damped mode near its resonance) lies that close to it, else
at the vertex where it lies on the wider side, else halfway; until each such peak's step
has measured neighbours within `resolution_hz` on both sides, so that the peak lies within
`resolution_hz` of it (for a peak with one maximum between its neighbours), or the
refinement budget is spent. The refinement steps are run as soon as a peak is bracketed,
so the frequency glides back only across the peak. :func:`refined_frequencies` applies the same rule to a response known at
any frequency (the linear model). Steps are returned in ascending frequency.

The system is any callable ``advance(u, h) -> y``: `u` (3, m) are the base displacement,
velocity and acceleration at the next m samples ``t_k``, ``t_{k+1} = t_k + h``, and `y`
(n_out, m) the outputs at ``t_{k+1}``, as a co-simulation master steps an FMU
(:meth:`harness.master.FmuMaster.stepper`); tests pass a linear model. The sample interval
may differ from step to step (`dt` a function of the step frequency): a step's glide runs at
the interval of its higher end, its settle dwell and windows at its own, so each step is
sampled uniformly from its start. Pure compute, no I/O; the same system and settings give
the same record, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.excitation import ContinuousSine, Excitation, check_below_nyquist, concatenate
from harness.frf import fundamental, ringing_lines
from mgsp_core.validation import check_integer, check_positive, check_range, fail

__all__ = ["DwellRule", "PeakRefinement", "SteppedRecord", "SteppedSine", "cycles", "measure_stepped",
           "refined_frequencies", "stepped_sine", "window_statistics"]


@dataclass(frozen=True)
class DwellRule:
    """How long each step of a stepped sine dwells.

    Attributes
    ----------
    settle_cycles : ndarray of int, shape (n_steps,)
        Cycles before the first measure window, >= 0 (the first step's >= `ramp_cycles`:
        its ramp is part of them).
    measure_cycles : ndarray of int, shape (n_steps,)
        Cycles per measure window, >= 1.
    transition_s : float
        Duration of the frequency glide between steps [s], > 0.
    ramp_cycles : int
        Cycles of the C2 start taper (first step), >= 0.
    tolerance : float
        Relative standard error and drift of a settled step's estimate [-] (see the module
        text), in [0, 1); 0 (default) = one window per step (fixed dwell).
    max_dwell_s : float
        Longest dwell of a step, settle included [s], finite and > 0 with a tolerance > 0
        (at least four windows are measured); unused with a tolerance of 0 (default inf).
    """

    settle_cycles: np.ndarray
    measure_cycles: np.ndarray
    transition_s: float
    ramp_cycles: int
    tolerance: float = 0.0
    max_dwell_s: float = np.inf


@dataclass(frozen=True)
class PeakRefinement:
    """Where a stepped sine adds steps: around the peaks of one output's ``|H|`` (module text).

    Attributes
    ----------
    output : int
        Output row whose peaks are located; one of the judged rows.
    resolution_hz : float
        A peak's step is done when its measured neighbours lie within this [Hz], > 0.
    settle_s, measure_s : float
        Settle dwell and measure window of an added step [s] (:func:`cycles`), > 0.
    least_cycles : int
        Fewest settle and measure cycles of an added step, >= 1.
    peak_fraction : float
        Local maxima below this fraction of the largest ``|H|`` so far are not refined
        [-], in [0, 1].
    max_steps : int
        Most steps added in one run, >= 0.
    """

    output: int
    resolution_hz: float = 0.1
    settle_s: float = 0.2
    measure_s: float = 0.1
    least_cycles: int = 3
    peak_fraction: float = 0.1
    max_steps: int = 16


@dataclass(frozen=True)
class SteppedSine:
    """A fixed-dwell stepped sine and the windows in which to measure each step.

    Attributes
    ----------
    excitation : Excitation
        The whole record, all steps in sequence (shape (n,) each).
    step_frequency : ndarray, shape (n_steps,)
        Frequency of each step [Hz].
    measure_slices : ndarray of int, shape (n_steps, 2)
        ``[start, stop)`` sample indices of each step's measure window, which lies in
        the constant-amplitude part of the step, after the settle cycles.
    """

    excitation: Excitation
    step_frequency: np.ndarray
    measure_slices: np.ndarray


@dataclass(frozen=True)
class SteppedRecord:
    """A stepped-sine run: the whole record and where each step was measured.

    Attributes
    ----------
    excitation : Excitation
        Base motion at every sample (shape (n,) each).
    outputs : ndarray, shape (n_out, n)
        System outputs at the same samples.
    step_frequency : ndarray, shape (n_steps,)
        Step frequencies [Hz].
    measure_slices : ndarray of int, shape (n_steps, 2)
        ``[start, stop)`` samples over which each step is estimated (its second half of
        windows; the one window with a tolerance of 0).
    windows : ndarray of int, shape (n_steps,)
        Measure windows run per step.
    uncertainty : ndarray, shape (n_steps,)
        Relative standard error of the estimate of the judged outputs [-] (nan with
        fewer than two windows in the second half).
    drift : ndarray, shape (n_steps,)
        Relative difference of the two halves' means [-] (nan with one window).
    settled : ndarray of bool, shape (n_steps,)
        The step met the tolerance (all True with a tolerance of 0).
    dwell_s : ndarray, shape (n_steps,)
        Time spent at each step frequency, settle included [s].
    interval_s : ndarray, shape (n_steps,)
        Sample interval of each step's settle dwell and windows [s].
    lines_hz : ndarray, shape (n_steps, ESTIMATE_LINES)
        The lines fitted with each step's fundamental in its estimate [Hz] (module text),
        nan-padded (all nan where its windows fitted none, so with a tolerance of 0); pass them to
        :func:`harness.frf.stepped_sine_frf`.
    window_lines_hz : ndarray, shape (n_steps, RINGING_LINES)
        The lines fitted with the fundamental in each step's windows [Hz], by which the
        dwell rule judged it (module text), nan-padded (all nan with a tolerance of 0).
    """

    excitation: Excitation
    outputs: np.ndarray
    step_frequency: np.ndarray
    measure_slices: np.ndarray
    windows: np.ndarray
    uncertainty: np.ndarray
    drift: np.ndarray
    settled: np.ndarray
    dwell_s: np.ndarray
    interval_s: np.ndarray
    lines_hz: np.ndarray
    window_lines_hz: np.ndarray


#: fewest windows of a step with a tolerance > 0
MIN_WINDOWS = 4
#: least distance of a fitted line from the step frequency and from another line [cycles per
#: measure window]; the off-resonance ringing study (docs/studies/off-resonance-ringing.md)
#: separated lines 0.9 and 1.6 cycles per window away
LINE_SEPARATION_CYCLES = 0.5
#: most lines fitted beside a step's fundamental: on the linear model the glides leave two
#: modes ringing in Z/Z, the suspension's and a higher one (docs/studies/stepped-dwell-linear.md)
RINGING_LINES = 2
#: most lines fitted beside a step's fundamental in its estimate, found over the estimate's
#: samples (module text): on the locked bed's structure at 93 % fill, after the glides, four
#: put the off-resonance steps within 0.45 % of the exact steady state (X's 220 Hz, |H| 0.003,
#: 3.3 %), where the windows' two left up to 4.6 % (X) and 5.8 % (thetaX) off
#: (docs/studies/speed-levers.md, twenty-first session); six gained nothing
ESTIMATE_LINES = 4
#: how much further than LINE_SEPARATION_CYCLES the longer windows of a step beside a known
#: line put it (module text): the line's frequency found in the step's own record may lie
#: closer than the previous step's estimate
SEPARATING_MARGIN = 1.25


def cycles(seconds, frequency, least):
    """Whole cycles covering `seconds` [s] at `frequency` [Hz] (array_like), at least `least`."""
    return np.maximum(np.ceil(seconds * np.asarray(frequency, dtype=float)).astype(int), least)


def window_statistics(h):
    """Estimate statistics of a step's per-window transmissibilities.

    Parameters
    ----------
    h : ndarray, complex, shape (n_windows, n_judged)
        ``H_w`` of each window.

    Returns
    -------
    first : int
        Index of the first window of the second half (``n_windows // 2``).
    uncertainty : float
        ``||std(H_w)|| / sqrt(n_half) / ||mean(H_w)||`` over the second half [-] (nan
        below two windows there).
    drift : float
        The means of the second half's two halves, ``||mean(early) - mean(late)||``, over
        ``||mean(second half)||`` [-] (nan below two windows in the second half).
    """
    n = h.shape[0]
    first = n // 2
    second = h[first:]
    mean = second.mean(axis=0)
    scale = np.linalg.norm(mean)
    if second.shape[0] < 2:
        return first, np.nan, np.nan
    uncertainty = np.linalg.norm(second.std(axis=0, ddof=1)) / np.sqrt(second.shape[0]) / scale
    q = second.shape[0] // 2
    drift = np.linalg.norm(second[:q].mean(axis=0) - second[q:].mean(axis=0)) / scale
    return first, uncertainty, drift


def stepped_sine(frequencies, dt, amplitude, rule: DwellRule, amplitude_kind="displacement") -> SteppedSine:
    """The fixed-dwell stepped sine (`rule` with a tolerance of 0), made before any system runs.

    Each step settles for ``rule.settle_cycles[k]`` cycles and is measured in one window of
    ``rule.measure_cycles[k]`` cycles; the record ends with the last window. A window's
    samples generally span a non-integer number of cycles, so estimate the fundamental by a
    least-squares fit at the known frequency (:func:`harness.frf.stepped_sine_frf`).

    Parameters
    ----------
    frequencies : array_like, shape (n_steps,)
        Step frequencies [Hz], each > 0 and below ``1 / (2 dt)``.
    dt : float
        Sample interval [s], > 0.
    amplitude : float
        Displacement amplitude [m or rad] or acceleration amplitude [m/s^2 or rad/s^2]
        of the steady part of every step, finite and > 0.
    rule : DwellRule
        With ``tolerance == 0``: a dwell until steady depends on the response (use
        :func:`measure_stepped`).
    amplitude_kind : {'displacement', 'acceleration'}
        Meaning of `amplitude`; for 'acceleration' the displacement amplitude is
        ``amplitude / (2 pi f(t))**2``, i.e. ``amplitude / (2 pi f_k)**2`` in step ``k``.

    Returns
    -------
    SteppedSine
    """
    if rule.tolerance != 0:
        fail("DwellRule.tolerance", rule.tolerance, "must be 0 for a signal made beforehand (a dwell "
                                                    "until steady needs the response: measure_stepped)")
    frequencies, blocks, steps = _run_schedule(frequencies, dt, amplitude, amplitude_kind, rule)
    return SteppedSine(concatenate(blocks), frequencies, steps["measure_slices"])


def measure_stepped(advance, initial_output, frequencies, dt, amplitude, rule: DwellRule, judged,
                    amplitude_kind="displacement", progress=None, refine: PeakRefinement | None = None
                    ) -> SteppedRecord:
    """Run a stepped sine on `advance`, each step dwelling as `rule` says.

    Parameters
    ----------
    advance : callable
        ``advance(u, h) -> y`` with `u` (3, m) base displacement, velocity, acceleration
        [m, m/s, m/s^2 or rad, rad/s, rad/s^2] at the next m samples, `h` [s] their interval,
        and `y` (n_out, m) the outputs one sample later.
    initial_output : array_like, shape (n_out,)
        Outputs at t = 0.
    frequencies : array_like, shape (n_steps,)
        Step frequencies [Hz], each > 0 and below ``1 / (2 dt)``, run in this order.
    dt : float or callable(float) -> float
        Sample interval = communication step [s], or the interval of a step at a frequency
        [Hz] (module text).
    amplitude : float
        Base displacement [m or rad] (or acceleration, see `amplitude_kind`) amplitude.
    rule : DwellRule
    judged : sequence of int
        Output rows whose transmissibility decides when a step is settled.
    amplitude_kind : {'displacement', 'acceleration'}
    progress : callable(int, int, float), optional
        Called before the first step and after each step with the steps done, the steps
        known so far (given plus added) and the time simulated [s].
    refine : PeakRefinement, optional
        Add steps that locate the peaks of ``refine.output`` (module text).

    Returns
    -------
    SteppedRecord
        Its steps in ascending frequency.
    """
    judged = list(judged)
    if not judged:
        fail("judged", judged, "give at least one output row")
    if refine is not None:
        _check_refinement(refine, judged)
    # column i of the outputs' parts, stacked, is the output at sample i (t_i); ends[j] is the
    # samples of the blocks run up to part j
    outputs, played, ends = [np.asarray(initial_output, dtype=float)[:, None]], [], [0]

    def run(block, h):
        outputs.append(np.asarray(advance(np.vstack([block.displacement, block.velocity,
                                                     block.acceleration]), h), dtype=float))
        played.append(block)
        ends.append(ends[-1] + block.time.size)

    # the windows whose estimates are kept: ((step start, end of its first window), lines,
    # estimates); a window's estimate depends only on its samples and the lines, so it is
    # reused while they stay
    kept = [None, None, []]

    def windows_h(step_start, bounds, f, fit_lines, step_dt):
        # the step's samples from its first block on (a step starts at a block's start)
        j = ends.index(step_start)
        t = np.concatenate([b.time for b in played[j:]])
        x = np.concatenate([b.displacement for b in played[j:]])
        y = np.hstack([outputs[j][judged, -1:]] + [o[judged] for o in outputs[j + 1:]])[:, :t.size]
        window_s = (bounds[1] - bounds[0]) * step_dt
        lines = ringing_lines(t, y, f, LINE_SEPARATION_CYCLES / window_s, 1.0 / window_s, RINGING_LINES) \
            if fit_lines else np.full(RINGING_LINES, np.nan)
        if kept[0] != (step_start, bounds[1]) or not np.array_equal(kept[1], lines, equal_nan=True):
            kept[:] = (step_start, bounds[1]), lines, []
        h = kept[2]
        for a, b in zip(bounds[len(h):-1], bounds[len(h) + 1:]):
            w = slice(a - step_start, b - step_start)
            h.append(fundamental(t[w], y[:, w], f, lines)[0] / fundamental(t[w], x[w], f, lines)[0])
        return np.array(h), lines

    row = None if refine is None else judged.index(refine.output)
    frequencies, blocks, steps = _run_schedule(frequencies, dt, amplitude, amplitude_kind, rule,
                                               run, windows_h, progress, refine, row)
    excitation = concatenate(blocks)
    y = np.hstack(outputs)[:, :excitation.time.size]
    steps["lines_hz"] = np.full((frequencies.size, ESTIMATE_LINES), np.nan)
    for k, (f, (a, b), h) in enumerate(zip(frequencies, steps["measure_slices"], steps["interval_s"])):
        if np.isfinite(steps["window_lines_hz"][k]).any():  # something rings beside the fundamental
            span_s = (b - a) * h
            steps["lines_hz"][k] = ringing_lines(excitation.time[a:b], y[judged, a:b], f,
                                                 LINE_SEPARATION_CYCLES / span_s, 1.0 / span_s, ESTIMATE_LINES,
                                                 known=steps["window_lines_hz"][k])
    order = np.argsort(frequencies, kind="stable")
    return SteppedRecord(excitation, y, frequencies[order], **{k: v[order] for k, v in steps.items()})


def refined_frequencies(frequencies, magnitude, refine: PeakRefinement) -> np.ndarray:
    """The steps a stepped sine with `refine` runs on a response known at any frequency.

    Parameters
    ----------
    frequencies : array_like, shape (n,)
        Given step frequencies [Hz], > 0.
    magnitude : callable(float) -> float
        ``|H|`` of the refined output at a frequency [Hz].
    refine : PeakRefinement

    Returns
    -------
    ndarray, shape (n + added,)
        Step frequencies in ascending order [Hz].
    """
    _check_refinement(refine, [refine.output])
    measured = []
    for f in _step_frequencies(np.atleast_1d(np.asarray(frequencies, dtype=float)), refine, measured):
        check_positive("frequency", f)
        measured.append((f, float(magnitude(f))))
    return np.sort(np.array([f for f, _ in measured]))


# ------------------------------------------------------------------------ internals


def _step_frequencies(frequencies, refine, measured):
    """The step frequencies in run order: each given one, then the refinement steps it calls
    for; `measured` is the list of (frequency [Hz], ``|H|``) of the steps run so far, which
    the caller appends to after each step."""
    added = 0
    for f in frequencies:
        yield float(f)
        while refine is not None and added < refine.max_steps:
            g = _refinement(measured, refine)
            if g is None:
                break
            added += 1
            yield g


def _refinement(measured, refine: PeakRefinement):
    """The next frequency [Hz] that locates a peak of the measured (frequency [Hz], ``|H|``)
    pairs, or None when every peak is located (module text)."""
    if len(measured) < 3:
        return None
    f, m = np.array(sorted(measured)).T
    res = refine.resolution_hz
    peaks = [i for i in range(1, f.size - 1)
             if m[i] >= m[i - 1] and m[i] >= m[i + 1] and m[i] >= refine.peak_fraction * m.max()]
    for i in sorted(peaks, key=lambda i: -m[i]):
        left, right = f[i] - f[i - 1], f[i + 1] - f[i]
        if max(left, right) <= res * (1 + 1e-9):
            continue
        side, gap = (1.0, right) if right >= left else (-1.0, left)
        v = _vertex(f[i - 1:i + 2], m[i - 1:i + 2])
        if v is not None and abs(v - f[i]) <= res:  # the peak is at this step: close its bracket
            return f[i] + side * res
        if v is not None and 0.5 * res < side * (v - f[i]) < gap - 0.5 * res:
            return v
        return f[i] + side * 0.5 * gap
    return None


def _vertex(f, m):
    """Abscissa [Hz] of the extremum of the parabola through (f, 1 / m^2), three points; None
    where it is not a minimum (or m has a zero)."""
    if np.any(m <= 0):
        return None
    a, b, _ = np.polyfit(f - f[1], 1.0 / m ** 2, 2)
    return None if a <= 0 else float(f[1] - b / (2 * a))


def _check_refinement(refine: PeakRefinement, judged):
    """Raise :class:`~mgsp_core.validation.InputError` naming a bad field of `refine`."""
    if refine.output not in judged:
        fail("PeakRefinement.output", refine.output, f"must be one of the judged output rows {judged}")
    for name in ("resolution_hz", "settle_s", "measure_s"):
        check_positive(f"PeakRefinement.{name}", getattr(refine, name))
    check_integer("PeakRefinement.least_cycles", refine.least_cycles, 1)
    check_range("PeakRefinement.peak_fraction", refine.peak_fraction, 0.0, 1.0)
    check_integer("PeakRefinement.max_steps", refine.max_steps, 0)


def _run_schedule(frequencies, dt, amplitude, amplitude_kind, rule: DwellRule, run=None, windows_h=None,
                  progress=None, refine=None, row=None):
    """The one sequencing of a stepped sine's blocks: per step the glide to it (after the
    first), the settle dwell and the measure windows (:func:`_measure_windows`).

    Parameters
    ----------
    frequencies, dt, amplitude, amplitude_kind, rule
        As in :func:`measure_stepped` (checked here).
    run : callable(Excitation, float), optional
        Called with every block in order and its sample interval [s]: the system moves
        through it.
    windows_h : callable(int, list of int, float, bool, float) -> (ndarray, ndarray), optional
        ``windows_h(step_start, bounds, f, fit_lines, h)``: the judged transmissibilities
        (n_windows, n_judged) of the step that began at sample `step_start`, in its windows
        ``[bounds[i], bounds[i + 1])`` at `f` [Hz] sampled every `h` [s], and the lines fitted
        with them [Hz] (RINGING_LINES, nan-padded; all nan without `fit_lines`); needed with a
        tolerance > 0 or a refinement.
    progress : callable(int, int, float), optional
        As in :func:`measure_stepped`.
    refine : PeakRefinement, optional
        Steps added after the given ones (:func:`_step_frequencies`).
    row : int, optional
        Index of ``refine.output`` among the judged rows.

    Returns
    -------
    frequencies : ndarray, shape (n_steps,)
        The step frequencies [Hz] as floats, in run order.
    blocks : list of Excitation
        The record's blocks in order.
    steps : dict
        ``measure_slices``, ``windows``, ``uncertainty``, ``drift``, ``settled``, ``dwell_s``,
        ``interval_s``, ``window_lines_hz`` as in :class:`SteppedRecord`, in run order.
    """
    if not callable(dt):
        check_positive("dt", dt)
    interval = dt if callable(dt) else (lambda f: dt)
    given = _checked(frequencies, interval, rule)
    settle_given, measure_given = list(rule.settle_cycles), list(rule.measure_cycles)
    sine = ContinuousSine(given[0], interval(given[0]), amplitude, amplitude_kind, rule.ramp_cycles / given[0])
    blocks, run_f, measured = [], [], []
    steps = {k: [] for k in ("measure_slices", "windows", "uncertainty", "drift", "settled", "dwell_s",
                             "interval_s", "window_lines_hz")}

    def play(block):
        blocks.append(block)
        if run is not None:
            run(block, sine.dt)
        return block

    if progress is not None:
        progress(0, given.size, 0.0)
    for k, f in enumerate(_step_frequencies(given, refine, measured)):
        if k < given.size:
            settle, measure = settle_given[k], measure_given[k]
        else:  # an added step lies between two given ones: below the Nyquist frequency
            settle, measure = (int(cycles(t, f, refine.least_cycles)) for t in (refine.settle_s,
                                                                                  refine.measure_s))
        if k:
            sine.resample(_checked_interval(interval, max(f, sine.frequency)))
            play(sine.glide(f, rule.transition_s))
        sine.resample(_checked_interval(interval, f))
        t_step, step_start = sine.time, sine.n_samples
        if settle:
            play(sine.dwell(settle / f))
        needs_h = refine is not None or rule.tolerance > 0
        starts, first, estimate, *statistics = _measure_windows(
            sine, f, measure / f, t_step, step_start, rule, play, windows_h if needs_h else None,
            steps["window_lines_hz"][-1] if steps["window_lines_hz"] else ())
        run_f.append(f)
        if refine is not None:
            measured.append((f, float(abs(estimate[row]))))
        for name, value in zip(("uncertainty", "drift", "settled", "window_lines_hz"), statistics):
            steps[name].append(value)
        steps["windows"].append(len(starts))
        steps["measure_slices"].append((starts[first], sine.n_samples))
        steps["dwell_s"].append(sine.time - t_step)
        steps["interval_s"].append(sine.dt)
        if progress is not None:
            progress(k + 1, max(given.size, k + 1), sine.time)
    return np.array(run_f), blocks, {
        "measure_slices": np.array(steps["measure_slices"], dtype=int).reshape(-1, 2),
        "windows": np.array(steps["windows"], dtype=int), "uncertainty": np.array(steps["uncertainty"]),
        "drift": np.array(steps["drift"]), "settled": np.array(steps["settled"], dtype=bool),
        "dwell_s": np.array(steps["dwell_s"]), "interval_s": np.array(steps["interval_s"]), "window_lines_hz": np.array(steps["window_lines_hz"], dtype=float).reshape(-1, RINGING_LINES)}


def _measure_windows(sine, f, window_s, t_step, step_start, rule: DwellRule, play, windows_h, known_lines=()):
    """Measure windows of `window_s` [s] at `f` [Hz] back to back until `rule` ends the step
    that began at `t_step` [s] and sample `step_start`: after one window with a tolerance of 0,
    else when the step is settled or the next window would pass the longest dwell (at least
    MIN_WINDOWS windows). `windows_h` (see :func:`_run_schedule`) is needed with a tolerance
    > 0, which fits the step's lines (module text); with a tolerance of 0 it gives the one
    window's estimate, without lines, if given. A step not settled after MIN_WINDOWS windows
    whose `known_lines` [Hz] (the previous step's) hold one too close to `f` to be told apart
    in a window measures from then on in windows long enough to separate it, the windows so
    far merged into them (module text).

    Returns
    -------
    starts : list of int
        First sample of each window.
    first : int
        Index of the first window of the estimate.
    estimate : ndarray or None
        Mean judged transmissibilities of the estimate's windows (None without `windows_h`).
    uncertainty, drift : float
        Of the estimate (nan with a tolerance of 0), see :func:`window_statistics`.
    settled : bool
    window_lines_hz : ndarray, shape (RINGING_LINES,)
        The lines fitted [Hz], nan-padded.
    """
    starts, t_first = [sine.n_samples], sine.time
    play(sine.dwell(window_s))
    while True:
        if rule.tolerance == 0:
            estimate = None if windows_h is None else windows_h(step_start, [starts[0], sine.n_samples], f,
                                                                False, sine.dt)[0][0]
            return starts, 0, estimate, np.nan, np.nan, True, np.full(RINGING_LINES, np.nan)
        h, lines = windows_h(step_start, starts + [sine.n_samples], f, True, sine.dt)
        first, uncertainty, drift = window_statistics(h)
        done = len(h) >= MIN_WINDOWS and uncertainty <= rule.tolerance and drift <= rule.tolerance
        if not done and len(h) == MIN_WINDOWS:
            m = _separating_windows(f, window_s, known_lines)
            if m > 1 and t_first - t_step + MIN_WINDOWS * m * window_s <= rule.max_dwell_s:
                starts, window_s = starts[::m], m * window_s
                rest = t_first + len(starts) * window_s - sine.time  # of the last long window
                if rest > 1e-9 * window_s:
                    play(sine.dwell(rest))
                continue
        if done or (len(h) >= MIN_WINDOWS and sine.time + window_s - t_step > rule.max_dwell_s * (1 + 1e-12)):
            return starts, first, h[first:].mean(axis=0), uncertainty, drift, done, lines
        starts.append(sine.n_samples)
        play(sine.dwell(window_s))


def _separating_windows(f, window_s, lines):
    """The fewest windows of `window_s` [s] in one, >= 1, in which each of `lines` [Hz] lies
    SEPARATING_MARGIN times LINE_SEPARATION_CYCLES cycles per window from `f` [Hz]."""
    gaps = np.abs(np.asarray(lines, dtype=float) - f)
    gaps = gaps[np.isfinite(gaps) & (gaps > 0)]
    if not gaps.size:
        return 1
    return max(1, int(np.ceil(SEPARATING_MARGIN * LINE_SEPARATION_CYCLES / (gaps.min() * window_s) - 1e-9)))


def _checked_interval(interval, f) -> float:
    """`interval` (callable, see :func:`_run_schedule`) at `f` [Hz], checked > 0 [s]."""
    dt = interval(f)
    check_positive(f"dt at {f:g} Hz", dt)
    return dt


def _checked(frequencies, interval, rule: DwellRule) -> np.ndarray:
    """The step frequencies as a float array, after checking them, their sample intervals
    (`interval` of a frequency [Hz] -> [s]) and `rule` (raises
    :class:`~mgsp_core.validation.InputError` naming the field)."""
    frequencies = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if frequencies.ndim != 1 or frequencies.size == 0:
        fail("frequencies", frequencies.tolist(), "give one frequency per step (1-D, at least one)")
    for k, f in enumerate(frequencies.tolist()):
        check_positive(f"frequencies[{k}]", f)
        check_below_nyquist(f"frequencies[{k}]", f, _checked_interval(interval, f))
    for name, low in (("settle_cycles", 0), ("measure_cycles", 1)):
        cycles = getattr(rule, name)
        if np.shape(cycles) != frequencies.shape:
            fail(f"DwellRule.{name}", cycles, f"give one integer per step ({frequencies.size})")
        for k, c in enumerate(np.asarray(cycles).tolist()):
            check_integer(f"DwellRule.{name}[{k}]", c, low)
    check_integer("DwellRule.ramp_cycles", rule.ramp_cycles, 0)
    if rule.ramp_cycles > rule.settle_cycles[0]:
        fail("DwellRule.ramp_cycles", rule.ramp_cycles, f"must be <= settle_cycles[0] = "
                                                        f"{int(rule.settle_cycles[0])} (the start taper "
                                                        f"is part of the first step's settling)")
    check_positive("DwellRule.transition_s", rule.transition_s)
    check_range("DwellRule.tolerance", rule.tolerance, 0.0, 1.0, hi_open=True)
    if rule.tolerance > 0:
        check_positive("DwellRule.max_dwell_s", rule.max_dwell_s)
    return frequencies

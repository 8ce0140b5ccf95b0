"""Stepped-sine measurement that dwells at each frequency until the response is steady.

The base follows one phase-continuous sine (:class:`harness.excitation.ContinuousSine`):
at each step frequency it settles for at least the given cycles, then measures windows
of the given cycles back to back, each giving the transmissibility of the judged outputs
``H_w`` (least-squares fundamental of each output over that of the input,
:func:`harness.frf.fundamental`). The first half of a step's windows counts as further
settling; the step's estimate is the fit over the second half. The step is *settled*
when, with at least four windows, both

* the standard error of the second half's mean, ``std(H_w) / sqrt(n_half) / ||mean||``,
  is at most the tolerance (the particle damper's response fluctuates from window to
  window; this bounds the noise of the estimate), and
* the means of the second half's own two halves differ by at most the tolerance (no
  transient left in the estimate: a decaying one makes them differ),

and the dwell ends there or at the longest dwell allowed, whichever comes first. The
frequency then glides to the next step (no phase jump, constant amplitude), so each step
starts from the steady state of its neighbour instead of from rest.

The system is any callable ``advance(u) -> y``: `u` (3, m) are the base displacement,
velocity and acceleration at the next m samples ``t_k`` and `y` (n_out, m) the outputs
at ``t_{k+1}``, as a co-simulation master steps an FMU
(:meth:`harness.master.FmuMaster.stepper`); tests pass a linear model. Pure compute,
no I/O; the same system and settings give the same record, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.excitation import ContinuousSine, Excitation, concatenate
from harness.frf import fundamental

__all__ = ["DwellRule", "SteppedRecord", "measure_stepped", "window_statistics"]


@dataclass(frozen=True)
class DwellRule:
    """How long a step dwells.

    Attributes
    ----------
    settle_cycles : ndarray of int, shape (n_steps,)
        Cycles before the first measure window, >= 0 (the first step's >= `ramp_cycles`).
    measure_cycles : ndarray of int, shape (n_steps,)
        Cycles per measure window, >= 1.
    tolerance : float
        Relative standard error of a settled step's estimate [-] (see the module text);
        0 = one window per step (fixed dwell).
    max_dwell_s : float
        Longest dwell of a step, settle included [s]; with a tolerance > 0 at least four
        windows are measured.
    transition_s : float
        Duration of the frequency glide between steps [s], > 0.
    ramp_cycles : int
        Cycles of the C2 start taper (first step).
    """

    settle_cycles: np.ndarray
    measure_cycles: np.ndarray
    tolerance: float
    max_dwell_s: float
    transition_s: float
    ramp_cycles: int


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


#: fewest windows of a step with a tolerance > 0
MIN_WINDOWS = 4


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


def measure_stepped(advance, initial_output, frequencies, dt, amplitude, rule: DwellRule, judged,
                    amplitude_kind="displacement") -> SteppedRecord:
    """Run a stepped sine on `advance`, dwelling at each step until it is steady.

    Parameters
    ----------
    advance : callable
        ``advance(u) -> y`` with `u` (3, m) base displacement, velocity, acceleration
        [m, m/s, m/s^2 or rad, rad/s, rad/s^2] at the next m samples and `y` (n_out, m) the
        outputs one sample later.
    initial_output : array_like, shape (n_out,)
        Outputs at t = 0.
    frequencies : array_like, shape (n_steps,)
        Step frequencies [Hz], each below ``1 / (2 dt)``.
    dt : float
        Sample interval = communication step [s].
    amplitude : float
        Base displacement [m or rad] (or acceleration, see `amplitude_kind`) amplitude.
    rule : DwellRule
    judged : sequence of int
        Output rows whose transmissibility decides when a step is settled.
    amplitude_kind : {'displacement', 'acceleration'}

    Returns
    -------
    SteppedRecord
    """
    frequencies = np.atleast_1d(np.asarray(frequencies, dtype=float))
    judged = list(judged)
    _check_rule(rule, frequencies.size)
    if not judged:
        raise ValueError("judged: give at least one output row")
    sine = ContinuousSine(frequencies[0], dt, amplitude, amplitude_kind,
                          rule.ramp_cycles / frequencies[0])
    blocks, outputs = [], [np.asarray(initial_output, dtype=float)[:, None]]
    n_steps = frequencies.size
    slices = np.empty((n_steps, 2), dtype=int)
    windows = np.zeros(n_steps, dtype=int)
    uncertainty, drift, dwell = np.full(n_steps, np.nan), np.full(n_steps, np.nan), np.zeros(n_steps)
    settled = np.zeros(n_steps, dtype=bool)

    def run(block):
        blocks.append(block)
        outputs.append(np.asarray(advance(np.vstack([block.displacement, block.velocity,
                                                     block.acceleration])), dtype=float))

    for k, f in enumerate(frequencies):
        if k:
            run(sine.glide(f, rule.transition_s))
        t_step = sine.time
        if rule.settle_cycles[k]:
            run(sine.dwell(rule.settle_cycles[k] / f))
        window_s = rule.measure_cycles[k] / f
        starts, h = [], []
        while True:
            starts.append(sine.n_samples)
            run(sine.dwell(window_s))
            # outputs at the window's samples: the last of the chunk before, then this one's
            y = np.hstack([outputs[-2][judged, -1:], outputs[-1][judged, :-1]])
            px, _ = fundamental(blocks[-1].time, blocks[-1].displacement, f)
            py, _ = fundamental(blocks[-1].time, y, f)
            h.append(py / px)
            if rule.tolerance == 0:
                first, settled[k] = 0, True
                break
            first, uncertainty[k], drift[k] = window_statistics(np.array(h))
            if len(h) >= MIN_WINDOWS and uncertainty[k] <= rule.tolerance and drift[k] <= rule.tolerance:
                settled[k] = True
                break
            if len(h) >= MIN_WINDOWS and sine.time + window_s - t_step > rule.max_dwell_s * (1 + 1e-12):
                break
        windows[k] = len(h)
        slices[k] = starts[first], sine.n_samples
        dwell[k] = sine.time - t_step
    excitation = concatenate(blocks)
    y = np.hstack(outputs)[:, :excitation.time.size]
    return SteppedRecord(excitation, y, frequencies, slices, windows, uncertainty, drift, settled, dwell)


def _check_rule(rule: DwellRule, n_steps: int) -> None:
    """Raise ValueError naming the field of `rule` that is out of range."""
    for name in ("settle_cycles", "measure_cycles"):
        v = np.asarray(getattr(rule, name))
        if v.shape != (n_steps,) or not np.issubdtype(v.dtype, np.integer):
            raise ValueError(f"DwellRule.{name} must be {n_steps} integers (one per step), got {v!r}")
    if (np.asarray(rule.settle_cycles) < 0).any() or (np.asarray(rule.measure_cycles) < 1).any():
        raise ValueError("DwellRule: settle_cycles must be >= 0 and measure_cycles >= 1")
    if not (isinstance(rule.ramp_cycles, (int, np.integer)) and 0 <= rule.ramp_cycles <= rule.settle_cycles[0]):
        raise ValueError(f"DwellRule.ramp_cycles must be an integer in [0, settle_cycles[0] = "
                         f"{rule.settle_cycles[0]}], got {rule.ramp_cycles!r}")
    if not 0.0 <= rule.tolerance < 1.0:
        raise ValueError(f"DwellRule.tolerance must be in [0, 1), got {rule.tolerance!r}")
    for name in ("max_dwell_s", "transition_s"):
        v = getattr(rule, name)
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"DwellRule.{name} must be a finite number > 0 s, got {v!r}")

"""Fill-fraction sweeps through the FMU: the case grid, on-disk results, local or dask workers.

* :func:`cases` -- the grid: fill fractions x input axes x the settings' extra grid.
* :func:`run_case` -- one case in the calling process: the paper's swept sine (H1) or a
  stepped sine that dwells until steady (:mod:`harness.stepped`) on one base axis through
  the FMU (:class:`harness.master.FmuMaster`, one per process, reused with ``reset``),
  transmissibility to the payload CM's six displacements.
* :func:`run_sweep` -- every case not already on disk, in local worker processes (default)
  or on a dask.distributed cluster (``scheduler=ADDRESS``); each finished case is written
  at once, atomically (temporary file, then rename), so an interrupted sweep resumes where
  it stopped and a rerun of a finished sweep computes nothing. Workers return their arrays
  to the caller, which alone writes: a cluster needs no shared file system.

Case files live in ``out_dir/cases/`` and are named by the case and a digest of the settings
that determine its result (:meth:`SweepSettings.digest`): a case computed under other
settings is never reused.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.case_design import design_file_digest
from harness.presets import SweepSettings
from mgsp_core.interface import AXES, LEG_OUTPUTS

__all__ = ["Case", "cases", "case_path", "load_case", "merge_runs", "run_case", "run_sweep", "runs_of"]

#: FMU outputs recorded for every case
RECORDED = ([f"payload_{a}" for a in AXES] + ["particle_dissipated_energy", "particle_kinetic_energy",
                                              "particle_overlap_max"] + list(LEG_OUTPUTS))
#: per-case results of the operating envelope (see run_case)
ENVELOPE = ("max_stroke_m", "max_flexure_rotation_rad", "max_flexure_strain", "max_payload_rotation_rad",
            "within_envelope")


@dataclass(frozen=True)
class Case:
    """One point of the grid.

    Attributes
    ----------
    input : str
        Base input axis.
    fill : float
        Fill fraction [-].
    grid : tuple of (str, value)
        Values of the settings' extra grid parameters.
    level : float or None
        Excitation level (see :attr:`SweepSettings.levels`); None without levels.
    """

    input: str
    fill: float
    grid: tuple = ()
    level: float | None = None

    def name(self) -> str:
        """File-name-safe label, e.g. ``z_fill0.2500``, ``rx_fill0.9300_restitution0.8`` or
        ``x_fill0.5000_level0.5``."""
        extra = "".join(f"_{k}{v}" for k, v in self.grid)
        if self.level is not None:
            extra += f"_level{self.level:.6g}"
        return re.sub(r"[^A-Za-z0-9_.+-]", "-", f"{self.input}_fill{self.fill:.4f}{extra}")

    def parameters(self, settings: SweepSettings) -> dict:
        """FMU parameter values of this case."""
        p = dict(settings.parameters)
        p.update(dict(self.grid))
        p["fill_fraction"] = self.fill
        return settings.case_parameters(p, self.input)


def cases(settings: SweepSettings) -> list[Case]:
    """All cases of a (validated) settings' grid, in grid order (grid, level, input, fill)."""
    names = list(settings.grid)
    combos = list(itertools.product(*(settings.grid[n] for n in names))) or [()]
    levels = settings.levels or (None,)
    return [Case(a, f, tuple(zip(names, combo)), level)
            for combo in combos for level in levels for a in settings.inputs for f in settings.fills]


def case_path(out_dir: str | Path, settings: SweepSettings, case: Case, run: int | None = None) -> Path:
    """Where a case's result is stored (an exact case, :func:`is_exact`, under its own name),
    or with `run` one of its independent runs (:func:`runs_of`) until the case is whole; a
    case built from a design file (``config_file``) carries its contents' digest
    (:func:`~harness.case_design.design_file_digest`)."""
    tag = "_exact" if is_exact(case, settings) else ""
    if run is not None:
        tag += f"_run{run + 1}of{settings.step_runs}"
    design = design_file_digest(case.parameters(settings))
    if design:
        tag += f"_design{design}"
    return Path(out_dir) / "cases" / f"{case.name()}{tag}_{settings.digest()}.npz"


def runs_of(case: Case, settings: SweepSettings) -> list:
    """The independent runs of a case: ``[None]`` (the whole case in one run) or the indices
    of its :attr:`SweepSettings.step_runs` runs of contiguous steps."""
    if settings.step_runs == 1 or is_exact(case, settings):
        return [None]
    return list(range(settings.step_runs))


def is_exact(case: Case, settings: SweepSettings) -> bool:
    """Whether the linear model answers a case exactly: no particles and a steady-state
    (stepped sine) transmissibility, which is python-control's frequency response; such a
    case is computed, not simulated."""
    return case.fill == 0.0 and settings.excitation == "stepped"


# ---------------------------------------------------------------- one case (worker side)

_MASTERS: dict = {}


def _master(cache_dir, fmu_path=None):
    """This process's FmuMaster: the given FMU (or the one built or found in cache_dir),
    extracted once and reused for every case the process runs."""
    from harness.master import FmuMaster, ensure_fmu

    fmu = Path(fmu_path) if fmu_path is not None and Path(fmu_path).is_file() else ensure_fmu(cache_dir)
    m = _MASTERS.get(fmu)
    if m is None:
        for old in _MASTERS.values():
            old.close()
        _MASTERS.clear()
        m = _MASTERS[fmu] = FmuMaster(fmu)
    return m


def run_case(case: Case, settings: SweepSettings, cache_dir=None, fmu_path=None, progress=None,
             run: int | None = None) -> dict:
    """Simulate one case (or one of its independent runs) and estimate its transmissibilities.

    Parameters
    ----------
    case : Case
    settings : SweepSettings
        Validated settings.
    run : int, optional
        Only this of the case's :attr:`SweepSettings.step_runs` runs (:func:`runs_of`), its
        chunk of the steps (:func:`harness.presets.step_chunks`); :func:`merge_runs` joins
        the runs' results into the case's.
    cache_dir : path, optional
        FMU cache (see :func:`harness.master.ensure_fmu`).
    fmu_path : path, optional
        The FMU to use (the sweep passes the one it resolved, so that every case of a sweep
        runs the same FMU even if the sources change meanwhile); built when absent.
    progress : callable(int, int, float), optional
        Called as the case runs with its steps (a swept sine: percent) done, their number and
        the time simulated [s].

    Returns
    -------
    dict
        ``frequency`` (n_f,) [Hz] (swept: the bins in [f_start, f_end]; stepped: the step
        frequencies); ``H`` (6, n_f) complex, payload CM displacement [m or rad] over base
        displacement [m or rad] for the outputs x, y, z, rx, ry, rz; ``coherence`` (6, n_f)
        [-] (nan for a stepped sine); ``dissipated_energy_j``,
        ``max_kinetic_energy_j`` [J]; ``max_overlap_ratio``, the largest contact overlap over
        the particle radius [-]; ``wall_time_s``, ``simulated_s`` [s]; ``communication_step_s``
        [s] (:meth:`SweepSettings.communication_step`, a stepped sine's shortest; nan where
        exact); ``host`` pid; ``representative_cells``, the cells simulated (nan without
        particles; :meth:`SweepSettings.case_parameters`); stepped only, per step (n_f,): ``step_uncertainty`` and
        ``step_drift`` [-] (see :mod:`harness.stepped`), ``step_settled`` (bool),
        ``step_dwell_s`` [s] (0 where exact), ``step_communication_step_s`` [s] (nan where
        exact), ``step_locked`` (bool: from the locked bed, :meth:`SweepSettings.locked`); per step
        (``harness.stepped.ESTIMATE_LINES``, n_f): ``step_lines_hz`` [Hz], the lines fitted beside
        the fundamental in the step's estimate, nan-padded; the operating envelope (:data:`ENVELOPE`): the largest bellows stroke [m], bending rotation across
        a flexural hinge [rad] and the surface strain it implies [-], and payload rotation
        [rad] over the run (simulated: from the FMU's outputs at every sample, transients
        included; exact: the steady-state amplitudes at the steps), and whether the stroke
        and the strain stay within the design's limits (``leg.bellows.stroke_limit_m``,
        ``leg.hinge.yield_strain``).
    """
    t0 = time.perf_counter()
    if run is not None:
        from harness.presets import step_chunks

        f = settings.frequencies_hz
        amplitude, kind = _base_amplitude(case, settings)
        simulated = ~settings.locked(case.parameters(settings), case.input, f, amplitude, kind)
        settings = dataclasses.replace(settings, frequencies_hz=step_chunks(f, settings.step_runs, simulated)[run])
    if is_exact(case, settings):
        m = _run_linear(case, settings)
    else:
        run = _run_swept if settings.excitation == "swept" else _run_stepped
        m = run(case, settings, _master(cache_dir, fmu_path), progress)
    return {
        "frequency": m.frequency, "H": m.H, "coherence": m.coherence,
        **_envelope(m.envelope, case, settings),
        "dissipated_energy_j": float(m.outputs["particle_dissipated_energy"][-1]),
        "max_kinetic_energy_j": float(np.max(m.outputs["particle_kinetic_energy"])),
        "max_overlap_ratio": float(np.max(m.outputs["particle_overlap_max"])),
        "wall_time_s": time.perf_counter() - t0, "simulated_s": m.simulated_s,
        "communication_step_s": m.communication_step_s,
        "nperseg": m.nperseg, "nfft": m.nfft, "host": os.getpid(), "exact": m.exact,
        "representative_cells": _cells(case, settings), **m.per_step,
    }


def _cells(case: Case, s: SweepSettings) -> float:
    """The representative cells the case simulated (nan without particles)."""
    from harness.case_design import simulated_cells

    n = simulated_cells(case.parameters(s))
    return float(n) if n else float("nan")


def merge_runs(parts: list) -> dict:
    """A case's result (:func:`run_case`) from those of its independent runs, in run order
    (ascending chunks of steps): the steps side by side; energies, wall and simulated times
    summed; the envelope's and the overlap's largest values; within the envelope if every
    run is."""
    out = dict(parts[0])
    for k in ("frequency", "H", "coherence", *(k for k in parts[0] if k.startswith("step_"))):
        out[k] = np.concatenate([np.asarray(p[k]) for p in parts], axis=-1)
    for k in ("dissipated_energy_j", "wall_time_s", "simulated_s"):
        out[k] = float(sum(p[k] for p in parts))
    for k in ("max_kinetic_energy_j", "max_overlap_ratio", *ENVELOPE[:-1]):
        out[k] = float(max(p[k] for p in parts))
    out["communication_step_s"] = float(min(p["communication_step_s"] for p in parts))
    out["within_envelope"] = all(bool(p["within_envelope"]) for p in parts)
    return out


@dataclass(frozen=True)
class _Measured:
    """What one excitation kind gives of a case (see :func:`run_case` for the fields).

    Attributes
    ----------
    frequency : ndarray, shape (n_f,)
    H, coherence : ndarray, shape (6, n_f)
    outputs : dict of str -> ndarray, shape (n,)
        The :data:`RECORDED` FMU outputs at every sample.
    simulated_s : float
    nperseg, nfft : int
        Of the Welch estimate (0 for a stepped sine).
    per_step : dict of str -> ndarray, shape (n_f,)
        The stepped sine's ``step_*`` results (empty for a swept sine).
    exact : bool
        Computed from the linear model rather than simulated (:func:`is_exact`).
    communication_step_s : float
        The step the FMU ran at [s] (:meth:`SweepSettings.communication_step`; a stepped
        sine's shortest; nan where exact).
    envelope : dict of str -> float
        ``max_stroke_m``, ``max_flexure_rotation_rad``, ``max_payload_rotation_rad``.
    """

    frequency: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    outputs: dict
    simulated_s: float
    envelope: dict
    nperseg: int = 0
    nfft: int = 0
    per_step: dict = field(default_factory=dict)
    exact: bool = False
    communication_step_s: float = np.nan


def _recorded_envelope(outputs: dict) -> dict:
    """The largest bellows stroke, hinge bending and payload rotation over a record."""
    return {"max_stroke_m": float(max(np.abs(outputs[n]).max() for n in LEG_OUTPUTS[:6])),
            "max_flexure_rotation_rad": float(np.max(outputs["flexure_rotation_max"])),
            "max_payload_rotation_rad": float(max(np.abs(outputs[f"payload_{a}"]).max() for a in AXES[3:]))}


def _envelope(measured: dict, case: Case, s: SweepSettings) -> dict:
    """The case's envelope results (:data:`ENVELOPE`) against its design's limits."""
    from harness.case_design import fmu_design

    leg = fmu_design(case.parameters(s)).leg
    strain = leg.hinge.bending_strain(measured["max_flexure_rotation_rad"])
    return {**measured, "max_flexure_strain": strain,
            "within_envelope": bool(measured["max_stroke_m"] <= leg.bellows.stroke_limit_m
                                    and strain <= leg.hinge.yield_strain)}


def _run_swept(case: Case, s: SweepSettings, master, progress=None) -> _Measured:
    """The paper's linear swept sine through the FMU (one run of fmpy), H1 by `s.estimator`."""
    from harness.excitation import linear_sweep
    from harness.frf import transmissibility
    from harness.master import base_motion_input

    h = s.communication_step(case.parameters(s))
    amplitude, kind = _base_amplitude(case, s)
    ex = linear_sweep(s.f_start, s.f_end, s.sweep_duration_s, h, amplitude, amplitude_kind=kind,
                      t_ramp=s.ramp_s, t_tail=s.tail_s)
    rec = master.run(base_motion_input(case.input, ex), RECORDED, h, case.parameters(s),
                     stop_time=float(ex.time[-1]), step_finished=_percent(progress, float(ex.time[-1])))
    n = min(ex.time.size, rec.time.size)
    if n < ex.time.size - 1:
        raise RuntimeError(f"case {case.name()}: the FMU stopped at t = {rec.time[-1]:.6g} s of "
                           f"{ex.time[-1]:.6g} s")
    outputs = {k: v[:n] for k, v in rec.outputs.items()}
    y = np.vstack([outputs[f"payload_{a}"] for a in AXES])
    est = transmissibility(ex.displacement[:n], y, h, settings=s.frf_settings(n))
    band = (est.frequency >= s.f_start) & (est.frequency <= s.f_end)
    return _Measured(est.frequency[band], est.H[:, band], est.coherence[:, band], outputs,
                     float(rec.time[n - 1]), _recorded_envelope(outputs), est.settings.nperseg, est.settings.nfft,
                     communication_step_s=h)


def _base_amplitude(case: Case, s: SweepSettings) -> tuple:
    """(amplitude, kind) of the case's base motion (:meth:`SweepSettings.base_amplitude`)."""
    from harness.case_design import fmu_design

    rim = fmu_design(case.parameters(s)).top_platform.radius_m if case.level is not None else 0.0
    return s.base_amplitude(case.input, case.level, rim)


def _percent(progress, t_stop: float):
    """fmpy's ``step_finished(time, recorder)`` calling ``progress(percent, 100, time)`` at
    every whole percent of `t_stop` [s] (None without `progress`)."""
    if progress is None:
        return None
    next_mark = [1]
    progress(0, 100, 0.0)

    def step_finished(t, recorder):
        if 100.0 * t >= next_mark[0] * t_stop:
            next_mark[0] = int(100.0 * t / t_stop) + 1
            progress(min(next_mark[0] - 1, 100), 100, t)
        return True

    return step_finished


def _run_stepped(case: Case, s: SweepSettings, master, progress=None) -> _Measured:
    """The stepped sine of the case: the steps its locked (or rolling) bed answers
    (:meth:`SweepSettings.locked`) from that bed's linear model, the others simulated
    (:func:`_simulate_stepped`); per step ``step_locked`` says which."""
    f = np.asarray(s.frequencies_hz, dtype=float)
    amplitude, kind = _base_amplitude(case, s)
    locked = s.locked(case.parameters(s), case.input, f, amplitude, kind)
    if not locked.any():
        m = _simulate_stepped(case, s, master, progress)
        return dataclasses.replace(m, per_step={**m.per_step, "step_locked": np.zeros(f.size, dtype=bool)})
    rm = s.locked_model(case.parameters(s), case.input)
    exact = _run_linear(case, dataclasses.replace(s, frequencies_hz=tuple(f[locked])), rm)
    if locked.all():
        return dataclasses.replace(exact, exact=False, per_step={**exact.per_step, "step_locked": locked})
    m = _simulate_stepped(case, dataclasses.replace(s, frequencies_hz=tuple(f[~locked])), master, progress)
    return _with_locked_steps(m, exact, locked)


def _with_locked_steps(m: _Measured, exact: _Measured, locked: np.ndarray) -> _Measured:
    """The simulated steps `m` and the locked bed's `exact` merged in frequency order
    (`locked` (n_f,) marks the latter); the envelope the larger of the two, the record and
    times the simulated part's."""
    H = np.empty((m.H.shape[0], locked.size), dtype=complex)
    H[:, locked], H[:, ~locked] = exact.H, m.H
    per_step = {}
    for k, v in m.per_step.items():
        v, e = np.asarray(v), np.asarray(exact.per_step[k])
        out = np.empty(v.shape[:-1] + (locked.size,), dtype=np.result_type(v, e))
        out[..., locked], out[..., ~locked] = e, v
        per_step[k] = out
    per_step["step_locked"] = locked
    envelope = {k: max(m.envelope[k], exact.envelope[k]) for k in m.envelope}
    freq = np.empty(locked.size)
    freq[locked], freq[~locked] = exact.frequency, m.frequency
    return dataclasses.replace(m, frequency=freq, H=H, coherence=np.full(H.shape, np.nan), envelope=envelope,
                               per_step=per_step)


def _simulate_stepped(case: Case, s: SweepSettings, master, progress=None) -> _Measured:
    """The stepped sine of `s.case_dwell_rule` through the FMU, the master stepping it
    (:meth:`harness.master.FmuMaster.stepper`), from rest over a ramp against the modes its
    start would leave ringing (:meth:`SweepSettings.ringing_modes`); the input's three
    payload axes judge when a step is steady."""
    from harness.frf import stepped_sine_frf
    from harness.presets import PAPER_OUTPUTS
    from harness.stepped import measure_stepped

    a = case.input
    parameters = case.parameters(s)
    advance, y0 = master.stepper([f"base_{a}", f"base_v{a}", f"base_a{a}"], RECORDED, parameters)
    judged = [RECORDED.index(f"payload_{o}") for o in PAPER_OUTPUTS[a]]
    amplitude, kind = _base_amplitude(case, s)
    steps = measure_stepped(advance, y0, s.run_order(), lambda f: s.communication_step(parameters, f),
                            amplitude, s.case_dwell_rule(parameters, a, amplitude, kind), judged,
                            amplitude_kind=kind, progress=progress,
                            refine=s.refinement(RECORDED.index(f"payload_{a}")))
    ex = steps.excitation
    outputs = dict(zip(RECORDED, steps.outputs))
    y = np.vstack([outputs[f"payload_{o}"] for o in AXES])
    est = stepped_sine_frf(ex.time, ex.displacement, y, steps.step_frequency, steps.measure_slices, steps.lines_hz)
    coherence = np.full(est.H.shape, np.nan)  # not defined for a fitted fundamental
    return _Measured(est.frequency, est.H, coherence, outputs, float(ex.time[-1]), _recorded_envelope(outputs),
                     per_step={
        "step_uncertainty": steps.uncertainty, "step_drift": steps.drift,
        "step_settled": steps.settled, "step_dwell_s": steps.dwell_s,
        "step_communication_step_s": steps.interval_s,
        "step_lines_hz": steps.lines_hz.T}, communication_step_s=float(steps.interval_s.min()))


def _run_linear(case: Case, s: SweepSettings, rm=None) -> _Measured:
    """The exact steady-state transmissibility at the step frequencies, from python-control's
    model of the case's design (its parameters and design file applied; what ``mgsp
    linear-frf`` gives), or from the modal sum of the reduced model `rm` (a locked bed's; the
    same to about 1e-13, without python-control's import, 1.5-2.5 s in each worker): no FMU,
    no particles. With a peak refinement, the steps it adds on the exact response at
    EXACT_RESOLUTION_HZ."""
    from harness.case_design import fmu_design
    from harness.presets import EXACT_RESOLUTION_HZ
    from harness.stepped import ESTIMATE_LINES, refined_frequencies
    from mgsp_core.structure.modal import leg_transmissibility, modal_transmissibility, reduced_model

    design = fmu_design(case.parameters(s))
    if rm is None:
        from mgsp_core.structure.linear import transmissibility

        rm = reduced_model(design)
    else:
        transmissibility = modal_transmissibility
    axis = AXES.index(case.input)
    refine = s.refinement(0, EXACT_RESOLUTION_HZ)
    f = np.asarray(s.frequencies_hz, dtype=float) if refine is None else refined_frequencies(
        s.frequencies_hz, lambda x: abs(transmissibility(rm, [x])[axis, axis, 0]), refine)
    H = transmissibility(rm, f)[:, axis, :]
    # the envelope: steady amplitudes at the steps (a hinge's rotation at most the norm of its
    # components' amplitudes)
    amplitude, kind = s.base_amplitude(case.input, case.level, design.top_platform.radius_m)
    base = amplitude / (2 * np.pi * f) ** 2 if kind == "acceleration" else np.full(f.size, amplitude)
    stroke, hinge = leg_transmissibility(rm, f)
    envelope = {"max_stroke_m": float((np.abs(stroke[:, axis]) * base).max()),
                "max_flexure_rotation_rad": float((np.sqrt((np.abs(hinge[:, :, axis]) ** 2).sum(axis=1))
                                                   * base).max()),
                "max_payload_rotation_rad": float((np.abs(H[3:]) * base).max())}
    zero = np.zeros(1)
    n = f.size
    return _Measured(f, H, np.full(H.shape, np.nan),
                     {"particle_dissipated_energy": zero, "particle_kinetic_energy": zero,
                      "particle_overlap_max": zero}, 0.0, envelope,
                     per_step={"step_uncertainty": np.zeros(n), "step_drift": np.zeros(n),
                               "step_settled": np.ones(n, dtype=bool), "step_dwell_s": np.zeros(n),
                               "step_communication_step_s": np.full(n, np.nan),
                               "step_lines_hz": np.full((ESTIMATE_LINES, n), np.nan),
                               "step_locked": np.zeros(n, dtype=bool)},
                     exact=True)


def _run_case_job(unit, settings, cache_dir, fmu_path=None, report=None, threads=1):
    """Worker entry point (top level, so it pickles): a unit (case, run) of :func:`runs_of` in,
    (unit, result) out; ``report(name, done, total, simulated_s)`` receives its progress; the
    DEM runs on `threads` threads."""
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    case, run = unit
    progress = None if report is None else functools.partial(report, _unit_name(unit, settings))
    return unit, run_case(case, settings, cache_dir, fmu_path, progress, run)


def _unit_name(unit, settings) -> str:
    case, run = unit
    return case.name() if run is None else f"{case.name()} run {run + 1}/{settings.step_runs}"


def _threads_per_worker(workers: int) -> int:
    """DEM threads for each of `workers` concurrent cases: the cores shared out, at least one
    (more threads than cores spin in each other's way)."""
    return max(1, len(os.sched_getaffinity(0)) // max(1, workers))


# ---------------------------------------------------------------- storage

#: what :func:`save_case` stores of the case itself, beside its result
_CASE_KEYS = ("input", "fill", "grid_names", "grid_values")


def save_case(path: Path, case: Case, result: dict) -> None:
    """Write a case atomically (temporary file in the same directory, then rename; removed if
    the write fails or is interrupted)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, input=case.input, fill=case.fill,
                     grid_names=np.array([k for k, _ in case.grid], dtype=str),
                     grid_values=np.array([str(v) for _, v in case.grid], dtype=str),
                     **{k: np.asarray(v) for k, v in result.items()})
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:  # a full disk, Ctrl-C, SIGTERM: no partial file left
        tmp.unlink(missing_ok=True)
        raise


def load_case(path: Path) -> dict:
    """A stored case's result (the dict of :func:`run_case`; the case's own coordinates,
    which :func:`save_case` stores beside it, left out)."""
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files if k not in _CASE_KEYS}
    for k in ("dissipated_energy_j", "max_kinetic_energy_j", "wall_time_s", "simulated_s"):
        out[k] = float(out[k])
    for k in ("nperseg", "nfft", "host"):
        out[k] = int(out[k])
    out["exact"] = bool(out.get("exact", False))
    for k in (*ENVELOPE[:-1], "max_overlap_ratio"):  # nan: stored before they were recorded
        out[k] = float(out.get(k, np.nan))
    out["within_envelope"] = bool(out.get("within_envelope", True))
    return out


# ---------------------------------------------------------------- the sweep

def _cost(case: Case) -> float:
    """Rough relative cost (particle count ~ fill) to start the slowest cases first; a
    swept sine's record is the same for every case, a stepped sine's length is not known
    before it runs."""
    return 0.02 + case.fill


def run_sweep(settings: SweepSettings, out_dir: str | Path, *, scheduler: str | None = None,
              cache_dir=None, progress: bool = True, on_case_done=None) -> dict:
    """Run every case of the grid not yet on disk; return all results.

    Parameters
    ----------
    settings : SweepSettings
        Validated settings.
    out_dir : path
        Results directory (case files in ``out_dir/cases``).
    scheduler : str, optional
        Address of a dask.distributed scheduler; default: local worker processes
        (``settings.jobs``; 1 runs in this process).
    cache_dir : path, optional
        FMU cache (default :func:`mgsp_core.cache.root`).
    progress : bool
        Show a tqdm progress bar with the time remaining, and inside the running cases their
        steps (a swept sine: percent) done, the time simulated and the time left (local runs).
    on_case_done : callable(case, result), optional
        Called after each case is stored (tests use it to interrupt a sweep).

    Returns
    -------
    dict of Case -> result dict
        Every case of the grid, in grid order.
    """
    from tqdm.auto import tqdm

    from harness.master import ensure_fmu

    out_dir = Path(out_dir)
    all_cases = cases(settings)
    results = {}
    parts: dict = {}  # case -> {run: result} of the runs on disk or done
    todo = []  # units (case, run)
    for c in all_cases:
        p = case_path(out_dir, settings, c)
        if p.is_file():
            results[c] = load_case(p)
            continue
        for r in runs_of(c, settings):
            q = case_path(out_dir, settings, c, r) if r is not None else None
            if q is not None and q.is_file():
                parts.setdefault(c, {})[r] = load_case(q)
            else:
                todo.append((c, r))
        if len(parts.get(c, ())) == settings.step_runs:  # every run on disk, stopped before the join
            results[c] = _join_runs(out_dir, settings, c, parts.pop(c))
    todo.sort(key=lambda u: -_cost(u[0]))
    n_todo = len({c for c, _ in todo})
    if todo:
        # built once, here: every worker runs this same file (exact cases need none)
        fmu = str(ensure_fmu(cache_dir)) if any(not is_exact(c, settings) for c, _ in todo) else None
        bar = tqdm(total=len(all_cases), initial=len(all_cases) - n_todo, unit="case",
                   desc=f"mgsp sweep ({settings.preset})", disable=not progress, smoothing=0.0)

        running = _CaseProgress(bar)

        def done(unit, result):
            case, run = unit
            running.finished(_unit_name(unit, settings), result["wall_time_s"])
            if run is None:
                save_case(case_path(out_dir, settings, case), case, result)
            else:  # one run of a case: kept on disk until the case is whole
                save_case(case_path(out_dir, settings, case, run), case, result)
                got = parts.setdefault(case, {})
                got[run] = result
                if len(got) < settings.step_runs:
                    return
                result = _join_runs(out_dir, settings, case, parts.pop(case))
            results[case] = result
            bar.update(1)
            if on_case_done is not None:
                on_case_done(case, result)

        try:
            if scheduler is not None:
                _run_dask(todo, settings, cache_dir, fmu, scheduler, done)
            elif settings.jobs == 1 or len(todo) == 1:
                for c in todo:
                    done(*_run_case_job(c, settings, cache_dir, fmu, running.report, _threads_per_worker(1)))
            else:
                _run_local(todo, settings, cache_dir, fmu, done, running)
        finally:
            bar.close()
    return {c: results[c] for c in all_cases}


def _join_runs(out_dir: Path, settings: SweepSettings, case: Case, runs: dict) -> dict:
    """Store a case joined from all its runs (run index -> result, :func:`merge_runs`) and
    remove the runs' own files; returns the case's result."""
    result = merge_runs([runs[r] for r in range(settings.step_runs)])
    save_case(case_path(out_dir, settings, case), case, result)
    for r in runs:
        case_path(out_dir, settings, case, r).unlink(missing_ok=True)
    return result


#: a local worker's queue of progress reports to the sweep (set by _worker_init)
_REPORTS = None


def _worker_init(reports) -> None:
    """Start of a local worker: keep the sweep's progress queue, and end the worker when the
    sweep's process has gone (killed outright, it cannot end its workers itself)."""
    import multiprocessing as mp
    import threading

    global _REPORTS
    _REPORTS = reports
    threading.Thread(target=_exit_with, args=(mp.parent_process(),), daemon=True).start()


def _exit_with(parent) -> None:
    """Wait for `parent` (a multiprocessing parent process) to end, then end this process."""
    parent.join()
    os._exit(1)


def _post(*report) -> None:
    """Put a local worker's progress report on the sweep's queue (top level, so it pickles)."""
    _REPORTS.put(report)


class _CaseProgress:
    """The progress inside the running cases, shown as the bar's postfix: per case the steps
    done of all, the time simulated and the time left at the rate so far."""

    def __init__(self, bar):
        self.bar = bar
        self.started: dict = {}
        self.text: dict = {}

    def report(self, name: str, done: int, total: int, simulated_s: float) -> None:
        now = time.perf_counter()
        t0 = self.started.setdefault(name, now)
        left = (now - t0) * (total - done) / done if done else float("nan")
        self.text[name] = f"{name} {done}/{total}, {simulated_s:.1f} s simulated, ~{left:.0f} s left"
        self.bar.set_postfix_str("; ".join(self.text.values()))

    def finished(self, name: str, wall_s: float) -> None:
        self.text.pop(name, None)
        self.started.pop(name, None)
        self.bar.set_postfix_str("; ".join(self.text.values()) or f"{name} {wall_s:.0f} s", refresh=False)


def _run_local(todo, settings, cache_dir, fmu, done, running):
    """The units on local worker processes (spawned: a clean interpreter each, the FMU owns its
    GIL use), their progress drained every 0.5 s. If this process stops (an error, Ctrl-C, or
    SIGTERM through :func:`harness.cli.main`), the workers are terminated before the exception
    goes on, so no case runs on unwatched; if it is killed outright, each worker ends itself
    (:func:`_worker_init`)."""
    import multiprocessing as mp
    import queue
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")
    reports = ctx.Queue()
    workers = min(settings.jobs, len(todo))
    threads = _threads_per_worker(workers)
    before = set(mp.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                               initargs=(reports,))
    try:
        pending = {pool.submit(_run_case_job, c, settings, cache_dir, fmu, _post, threads) for c in todo}
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            while True:
                try:
                    running.report(*reports.get_nowait())
                except queue.Empty:
                    break
            for fut in finished:
                done(*fut.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        started = set(mp.active_children()) - before  # the pool's workers
        for p in started:
            p.terminate()
        for p in started:
            p.join()
        raise
    finally:
        pool.shutdown()
        reports.close()


def _run_dask(todo, settings, cache_dir, fmu, scheduler, done):
    """Cases on a dask cluster: workers use `fmu` if they see it (same machine or a shared
    file system), else build their own from their installed sources."""
    from dask.distributed import Client, as_completed

    with Client(scheduler) as client:
        futures = [client.submit(_run_case_job, c, settings, cache_dir, fmu, pure=False,
                                 key=f"mgsp-{_unit_name(c, settings)}-{settings.digest()}-{time.time_ns()}".replace(" ", "-"))
                   for c in todo]
        try:
            for fut in as_completed(futures):
                done(*fut.result())
        except BaseException:
            client.cancel(futures)
            raise

"""Sweep results: the xarray Dataset, its NetCDF/CSV/UFF58 files and the summary table.

* :func:`assemble` -- the case results of :func:`harness.sweep.run_sweep` as one Dataset:
  dims ``(*grid, [level,] fill, input, output, frequency)`` (``level`` with levels);
  ``H`` (complex transmissibility, payload
  CM displacement over base displacement, m/m, rad/rad, or mixed for translation-rotation
  pairs), ``coherence``, per-case ``dissipated_energy_j``, ``max_kinetic_energy_j``,
  ``wall_time_s``, ``communication_step_s`` (nan where exact), ``representative_cells``
  (the cells a case simulated; nan without particles); the settings as JSON in
  ``attrs['settings']``.
* :func:`peak_amplification` -- the largest ``|H|`` in the sweep band and its frequency.
* :func:`summary_table` -- Markdown: peak amplification per fill for the paper's pairs,
  the change from 25 % to 93 % fill, beside the values the paper reports.
* :func:`packings_table` -- Markdown: with a ``seed`` grid dimension, each direct peak's
  median, range and spread over the packings of the particles.
* :func:`write_netcdf` / :func:`read_netcdf` (scipy engine; ``H`` stored as real and
  imaginary parts), :func:`write_csv`, :func:`write_uff58` (pyuff, one file per fill; none
  for a one-point frequency axis, which pyuff cannot write).
* :func:`write_linear_frf_csv` -- the linear reference's transmissibility from one base axis
  (``mgsp linear-frf``).
"""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path

import numpy as np

from harness.presets import EXACT_RESOLUTION_HZ, PEAK_BOUND, SweepSettings
from mgsp_core.config import OVERLAP_BOUND
from mgsp_core.interface import AXES

__all__ = ["PAPER_PAIRS", "PAPER_PEAKS", "UFF58_ONE_POINT_NOTE", "assemble", "draws_table",
           "half_power_damping", "level_characteristics", "modal_table", "with_modal_parameters", "level_table",
           "packings_table", "peak_amplification",
           "read_netcdf", "summary_table", "write_all", "write_csv", "write_linear_frf_csv", "write_netcdf",
           "write_uff58"]

#: the paper's figures 3-14 as (input, output), in its order
PAPER_PAIRS = (("z", "z"), ("z", "y"), ("z", "x"), ("x", "x"), ("x", "y"), ("x", "z"),
               ("rx", "rx"), ("rx", "ry"), ("rx", "rz"), ("rz", "rx"), ("rz", "ry"), ("rz", "rz"))
#: figure number of each pair in the paper
PAPER_FIGURE = {p: 3 + i for i, p in enumerate(PAPER_PAIRS)}
#: peak amplifications the paper's text reports, (input, output) -> (low-fill value, 93 % value);
#: the low-fill value is at 25 % fill except thetaZ/thetaZ (298.5 is without particles)
PAPER_PEAKS = {
    ("z", "z"): (25.0, 8.0), ("z", "x"): (98.0, 75.0), ("z", "y"): (10.0, 5.0),
    ("x", "x"): (164.0, 130.0), ("x", "y"): (14.0, 8.8), ("x", "z"): (9.9, 7.5),
    ("rx", "rx"): (287.0, 150.0), ("rx", "ry"): (73.0, 42.0), ("rx", "rz"): (40.6, 32.0),
    ("rz", "rx"): (201.0, 109.0), ("rz", "ry"): (251.0, 140.0), ("rz", "rz"): (298.5, 268.5),
}
LABEL = {"x": "X", "y": "Y", "z": "Z", "rx": "θX", "ry": "θY", "rz": "θZ"}
#: why a sweep of one frequency has no UFF58 files (:func:`write_uff58`)
UFF58_ONE_POINT_NOTE = ("UFF58: not written, the frequency axis has one point (pyuff cannot write a "
                        "one-point abscissa); the NetCDF and CSV files hold the result.")


#: units of the per-case results, by their names' last part
_UNITS = {"j": "J", "s": "s", "m": "m", "rad": "rad", "strain": "1", "ratio": "1", "cells": "1"}


def assemble(results: dict, settings: SweepSettings):
    """One Dataset from ``{Case: result}`` (every case of the settings' grid).

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    grid_names = list(settings.grid)
    first = next(iter(results.values()))
    stepped = "step_settled" in first
    case_freq = {case: np.asarray(r["frequency"]) for case, r in results.items()}
    freq = np.asarray(first["frequency"])
    if not all(np.array_equal(f, freq) for f in case_freq.values()):
        if not stepped:
            raise ValueError("swept-sine cases with different frequency bins cannot be assembled")
        freq = np.unique(np.concatenate(list(case_freq.values())))
    levels = ["level"] if settings.levels else []
    shape_case = ([len(settings.grid[g]) for g in grid_names] + [len(settings.levels)] * len(levels)
                  + [len(settings.fills), len(settings.inputs)])
    H = np.full(shape_case + [len(AXES), freq.size], np.nan + 0j)
    coh = np.full(H.shape, np.nan)
    per_case = {k: np.full(shape_case, np.nan) for k in
                ("dissipated_energy_j", "max_kinetic_energy_j", "wall_time_s", "simulated_s", "communication_step_s",
                 "max_stroke_m", "max_flexure_rotation_rad", "max_flexure_strain", "max_payload_rotation_rad",
                 "max_overlap_ratio", "representative_cells")}
    within = np.ones(shape_case, dtype=bool)
    per_step = {k: np.full(shape_case + [freq.size], np.nan) for k in
                (("step_uncertainty", "step_drift", "step_dwell_s", "step_communication_step_s") if stepped else ())}
    if stepped:  # the lines fitted beside each step's fundamental (harness.stepped)
        lines = np.full(shape_case + [np.shape(first["step_lines_hz"])[0], freq.size], np.nan)
    settled = np.zeros(shape_case + [freq.size], dtype=bool)
    locked = np.zeros(shape_case + [freq.size], dtype=bool)
    measured = np.zeros(shape_case + [freq.size], dtype=bool)
    exact = np.zeros(shape_case, dtype=bool)
    for case, r in results.items():
        idx = tuple(settings.grid[g].index(v) for g, v in case.grid) + (
            (settings.levels.index(case.level),) if levels else ()) + (
            settings.fills.index(case.fill), settings.inputs.index(case.input))
        at = np.searchsorted(freq, case_freq[case])
        H[idx][:, at] = r["H"]  # H[idx] is a view
        coh[idx][:, at] = r["coherence"]
        for k in per_case:
            per_case[k][idx] = r.get(k, np.nan)
        within[idx] = r.get("within_envelope", True)
        for k in per_step:
            per_step[k][idx + (at,)] = r[k]
        if stepped:
            settled[idx + (at,)] = r["step_settled"]
            locked[idx + (at,)] = r.get("step_locked", False)  # (absent from cases computed before it)
            lines[idx][:, at] = r["step_lines_hz"]
        measured[idx + (at,)] = True
        exact[idx] = r.get("exact", False)
    dims_case = grid_names + levels + ["fill", "input"]
    dims = dims_case + ["output", "frequency"]
    coords = {g: list(settings.grid[g]) for g in grid_names}
    if levels:
        coords["level"] = list(settings.levels)
    coords.update(fill=list(settings.fills), input=list(settings.inputs), output=list(AXES),
                  frequency=freq)
    ds = xr.Dataset(
        {"H": (dims, H, {"long_name": "transmissibility, payload CM displacement / base displacement",
                         "units": "m/m, rad/rad (m/rad or rad/m across kinds)"}),
         "coherence": (dims, coh, {"long_name": "ordinary coherence", "units": "1"}),
         **{k: (dims_case, v, {"units": _UNITS[k.rsplit("_", 1)[-1]]}) for k, v in per_case.items()},
         "within_envelope": (dims_case, within, {
             "long_name": "the largest bellows stroke and flexure strain of the run stay within the design's "
                          "limits (leg.bellows.stroke_limit_m, leg.hinge.yield_strain)"}),
         "exact": (dims_case, exact, {"long_name": "computed exactly from the linear model (no particles, "
                                                   "steady state: python-control), not simulated"})},
        coords=coords)
    if stepped:
        dims_step = dims_case + ["frequency"]
        ds["step_uncertainty"] = (dims_step, per_step["step_uncertainty"], {
            "long_name": "relative standard error of the step's estimate (the input's three "
                         "payload axes)", "units": "1"})
        ds["step_drift"] = (dims_step, per_step["step_drift"], {
            "long_name": "relative difference of the means of the estimate's two halves", "units": "1"})
        ds["step_settled"] = (dims_step, settled, {
            "long_name": "step settled within the settle tolerance before the longest dwell (False "
                         "where the case has no step, see step_measured)"})
        ds["step_locked"] = (dims_step, locked, {
            "long_name": "step computed from the locked bed's linear model (the particles rigidly added "
                         "to the payload: SweepSettings.locked_steps), not simulated"})
        ds["step_measured"] = (dims_step, measured, {
            "long_name": "the case has a step at this frequency (the axis is the union of the "
                         "cases' steps when peaks are refined; H is nan elsewhere)"})
        ds["step_dwell_s"] = (dims_step, per_step["step_dwell_s"], {
            "long_name": "time spent at the step frequency", "units": "s"})
        ds["step_communication_step_s"] = (dims_step, per_step["step_communication_step_s"], {
            "long_name": "communication step of the step's settle dwell and windows (SweepSettings."
                         "communication_step; nan where exact)", "units": "s"})
        ds["step_lines_hz"] = (dims_case + ["line", "frequency"], lines, {
            "long_name": "frequencies of the lines (modes ringing on after the glide) fitted beside the step's "
                         "fundamental; nan where none was (harness.stepped)", "units": "Hz"})
    ds["frequency"].attrs["units"] = "Hz"
    ds["fill"].attrs.update(units="1", long_name="fill fraction")
    if levels:
        ds["level"].attrs.update(long_name=settings.level_label(), level_kind=settings.level_kind)
    ds.attrs.update(
        title="MGSP particle-damped isolator: base-to-payload transmissibility",
        estimator=settings.estimator_label() + (
            f", nperseg {int(first['nperseg'])}, nfft {int(first['nfft'])}" if settings.excitation == "swept" else ""),
        excitation=settings.excitation_label(),
        rotational_input="pure rotation of the base about its centre, the other five base DOFs "
                         "held at 0 (the paper left the base's Z translation free for thetaX)",
        settings=json.dumps(settings.to_dict(), sort_keys=True))
    return ds


def peak_amplification(ds):
    """Largest ``|H|`` over the sweep band (bins with coherence not required).

    Returns
    -------
    peak : xarray.DataArray, dims ``(*grid, fill, input, output)``
    frequency : xarray.DataArray, same dims [Hz]
    """
    mag = np.abs(ds["H"])
    return mag.max("frequency"), mag.idxmax("frequency")


def _direct(da):
    """`da` at each input's own output (Z/Z for a Z input): the ``output`` dimension dropped."""
    import xarray as xr

    return da.sel(output=xr.DataArray(da["input"].values, dims="input")).drop_vars("output")


def first_of_other_dims(da, keep) -> dict:
    """The first value of each dimension of `da` not in `keep` (the tables show one point)."""
    return {g: da[g].values[0] for g in da.dims if g not in keep}


def half_power_damping(frequency, magnitude):
    """Damping ratio from the half-power band of the largest peak of ``|H|`` [-]: the
    frequencies where ``|H|`` falls to peak / sqrt(2) on either side (linear interpolation
    between the measured points), ``(f2 - f1) / (2 f_peak)``; nan where a side is not
    bracketed by points closer than half the band (interpolating farther misplaces it).
    frequency (n,) [Hz] increasing, magnitude (n,) (nan = none)."""
    has = np.isfinite(magnitude)
    f, m = np.asarray(frequency)[has], np.asarray(magnitude)[has]
    if f.size < 3:
        return np.nan
    k = int(np.argmax(m))
    half = m[k] / np.sqrt(2.0)
    below = np.flatnonzero(m[:k] < half)
    above = np.flatnonzero(m[k + 1:] < half) + k + 1
    if below.size == 0 or above.size == 0:
        return np.nan
    i, j = below[-1], above[0]
    f1 = np.interp(half, [m[i], m[i + 1]], [f[i], f[i + 1]])
    f2 = np.interp(half, [m[j], m[j - 1]], [f[j], f[j - 1]])
    if max(f[i + 1] - f[i], f[j] - f[j - 1]) > 0.5 * (f2 - f1):
        return np.nan
    return float((f2 - f1) / (2.0 * f[k]))


def level_characteristics(ds):
    """The damper's characteristic curves over level: per direct pair (an input's own
    output), fill and level, the peak ``|H|``, its frequency [Hz], the equivalent damping
    ratio of a single mode with that peak height, ``1 / (2 |H|_peak)`` [-], and the
    half-power damping ratio (:func:`half_power_damping`) [-].

    Returns
    -------
    xarray.Dataset
        Variables ``peak``, ``peak_frequency_hz``, ``zeta_peak``, ``zeta_half_power``, dims
        ``(*grid, level, fill, input)``.
    """
    import xarray as xr

    peak, f_peak = peak_amplification(ds)
    zeta_hp = xr.apply_ufunc(lambda m: half_power_damping(ds["frequency"].values, m), _direct(np.abs(ds["H"])),
                             input_core_dims=[["frequency"]], vectorize=True)
    top = _direct(peak)
    return xr.Dataset({"peak": top, "peak_frequency_hz": _direct(f_peak), "zeta_peak": 0.5 / top,
                       "zeta_half_power": zeta_hp})


#: peaks of each direct FRF given modal parameters (largest first), and the least height of
#: one beside the largest (a locked bed splits the suspension peak in two, docs/studies/locked-bed.md)
MODAL_PEAKS, MODAL_PEAK_FRACTION = 2, 0.1


def with_modal_parameters(ds):
    """`ds` with the natural frequency [Hz] and damping ratio [-] of the largest peaks of each
    case's direct FRF (the input's own output) from sdypy-EMA's LSCF poles
    (:func:`harness.frf.modal_parameters` over the whole band; on a single mode it recovers
    zeta to 0.5 %, while a band cut to where |H| exceeds a tenth of the peak was 10 % off),
    as ``modal_frequency_hz`` and ``modal_damping_ratio`` (dims of the cases and ``mode``:
    1 = the largest peak, 2 = the next with a 3 dB prominence and at least
    :data:`MODAL_PEAK_FRACTION` of the largest; nan where there is none, where the peak is
    at the band's edge, and, with a warning, where LSCF fails). Only for a swept sine's
    evenly spaced bins (LSCF needs them); a stepped sine's Dataset is returned unchanged,
    even where its steps are evenly spaced (a handful of steps around a peak is no band to
    fit poles on: 14 steps 0.5 Hz apart gave a 25.5 Hz pole for a peak at 30.5 Hz)."""
    import xarray as xr

    from harness.frf import find_frf_peaks, modal_parameters

    f = ds["frequency"].values
    if ("step_settled" in ds or f.size < 8
            or not np.allclose(np.diff(f), f[1] - f[0], rtol=1e-9, atol=0.0)):
        return ds
    h = _direct(ds["H"])

    def fit(hk):
        out = np.full((2, MODAL_PEAKS), np.nan)
        k = int(np.argmax(np.abs(hk)))
        if not 0 < k < f.size - 1:  # the peak at the band's edge: no mode inside
            return out[0], out[1]
        found = find_frf_peaks(f, hk, interpolate=False)
        others = [i for i in found.index[np.argsort(-found.magnitude)]
                  if i != k and abs(hk[i]) >= MODAL_PEAK_FRACTION * abs(hk[k])]
        guesses = [f[i] for i in [k, *others][:MODAL_PEAKS]]
        try:
            mp = modal_parameters(f, hk, guesses, f[0], f[-1])
        except Exception as exc:  # noqa: BLE001 -- an optional post-process never loses a sweep
            warnings.warn(f"LSCF found no pole near the peaks at {', '.join(f'{g:.4g}' for g in guesses)} Hz "
                          f"({type(exc).__name__}: {exc}); modal parameters left nan", stacklevel=2)
            return out[0], out[1]
        out[0, :len(guesses)] = mp.natural_frequency
        out[1, :len(guesses)] = mp.damping_ratio
        return out[0], out[1]

    fn, zeta = xr.apply_ufunc(fit, h, input_core_dims=[["frequency"]], output_core_dims=[["mode"], ["mode"]],
                              vectorize=True)
    mode = np.arange(1, MODAL_PEAKS + 1)
    out = ds.copy()
    out["modal_frequency_hz"] = fn.assign_coords(mode=mode).assign_attrs(
        units="Hz", long_name="LSCF natural frequency of the direct FRF's peaks (mode 1: the largest)")
    out["modal_damping_ratio"] = zeta.assign_coords(mode=mode).assign_attrs(
        units="1", long_name="LSCF damping ratio of those peaks")
    return out


def modal_table(ds) -> str:
    """Markdown: per input's own pair and fill, the LSCF natural frequency and damping ratio of
    the direct FRF's peaks (:func:`with_modal_parameters`; the largest first), beside the
    largest peak height's 1/(2 |H|)."""
    peak, _ = peak_amplification(ds)
    rest = first_of_other_dims(ds["modal_damping_ratio"], ("fill", "input", "mode"))
    rows = ["| pair | " + " | ".join(f"{100 * float(f):g} %" for f in ds["fill"].values) + " |",
            "|---|" + "---|" * ds.sizes["fill"]]
    for i in ds["input"].values:
        cells = []
        for f in ds["fill"].values:
            fn = ds["modal_frequency_hz"].sel(input=i, fill=f, **rest).values
            z = ds["modal_damping_ratio"].sel(input=i, fill=f, **rest).values
            p = float(peak.sel(input=i, output=i, fill=f, **rest))
            fits = [f"{a:.2f} Hz, ζ {b:.3g}" for a, b in zip(fn, z) if np.isfinite(b)]
            cells.append("; ".join(fits) + f" (1/(2|H|) {0.5 / p:.3g})" if fits else "n/a")
        rows.append(f"| {LABEL[i]}/{LABEL[i]} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def levels_beyond(ds, input_axis: str, fill: float, grid_point: dict | None = None) -> np.ndarray:
    """Per level (``ds["level"]`` order), whether the case of this input and fill (at
    `grid_point` of any other grid dimension) leaves the operating envelope."""
    if "within_envelope" not in ds:
        return np.zeros(ds.sizes["level"], dtype=bool)
    inside = ds["within_envelope"].sel(input=input_axis, fill=fill, **(grid_point or {}))
    return ~inside.transpose("level", ...).values.astype(bool).reshape(ds.sizes["level"])


def level_table(ds) -> str:
    """Markdown: per direct pair and fill, peak |H| and the two damping ratios at each level."""
    ch = level_characteristics(ds)
    levels = [float(v) for v in ds["level"].values]
    head = ["pair", "fill"] + [f"level {v:g}" for v in levels]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    rest = first_of_other_dims(ch["peak"], ("level", "fill", "input"))
    beyond = False
    for i in ch["input"].values:
        for f in ch["fill"].values:
            c = ch.sel(input=i, fill=f, **rest)
            cells = []
            for v, out in zip(levels, levels_beyond(ds, i, f, rest)):
                beyond |= bool(out)
                cells.append(f"{_fmt(float(c['peak'].sel(level=v)))}{'§' if out else ''} "
                             f"(ζ {float(c['zeta_peak'].sel(level=v)):.3g} / {float(c['zeta_half_power'].sel(level=v)):.3g})")
            rows.append(f"| {LABEL[i]}/{LABEL[i]} | {100 * float(f):g} % | " + " | ".join(cells) + " |")
    rows += ["", f"Level: {ds['level'].attrs.get('long_name', '')}. Each cell: peak |H| (ζ from the peak "
                 "height, 1/(2 |H|); ζ from the half-power band, nan where the steps do not bracket it)."
             + (" § beyond the operating envelope (a bellows stroke or a flexure's strain past the "
                "design's limit)." if beyond else "")]
    return "\n".join(rows)


def draws_table(ds) -> str:
    """Markdown: with a ``tolerance_seed`` dimension (Monte Carlo builds), per cross-axis pair
    of the paper and fill, the median, 90th percentile and largest peak |H| over the draws
    (first level and other grid values), beside the paper's."""
    peak, _ = peak_amplification(ds)
    peak = peak.sel(first_of_other_dims(peak, ("tolerance_seed", "fill", "input", "output")))
    n = ds.sizes["tolerance_seed"]
    rows = ["| pair (fig.) | fill | median | 90 % | largest | paper 25 % | paper 93 % |",
            "|---|---|---|---|---|---|---|"]
    for i, o in PAPER_PAIRS:
        if i == o or i not in ds["input"].values:
            continue
        for f in ds["fill"].values:
            p = peak.sel(input=i, output=o, fill=f).values
            p25, p93 = PAPER_PEAKS[(i, o)]
            rows.append(f"| {LABEL[o]}/{LABEL[i]} ({PAPER_FIGURE[(i, o)]}) | {100 * float(f):g} % | "
                        f"{_fmt(float(np.median(p)))} | {_fmt(float(np.quantile(p, 0.9)))} | "
                        f"{_fmt(float(p.max()))} | {_fmt(p25)} | {_fmt(p93)} |")
    rows += ["", f"Cross-axis peaks over {n} random builds (`tolerance_seed` 1-{n}) of the tolerances in the "
                 "settings' FMU parameters; the symmetric design gives none."]
    return "\n".join(rows)


def packings_table(ds, bound: float = PEAK_BOUND) -> str:
    """Markdown: with a ``seed`` dimension (packings of the particles), per direct pair and fill
    with particles, the peak |H| over the packings (first level and other grid values): median,
    range, spread ((largest - smallest) / median) and the peaks' frequencies. A spread of
    `bound` [-] or more is marked: there a single run's peak cannot be converged to `bound`
    whatever its dwell, and the range is the result (docs/studies/sweep-direction.md)."""
    peak, f_peak = peak_amplification(ds)
    sel = first_of_other_dims(peak, ("seed", "fill", "input", "output"))
    peak, f_peak, settled = peak.sel(sel), f_peak.sel(sel), peak_settled(ds).sel(sel)
    n = ds.sizes["seed"]
    rows = ["| pair | fill | median | range | spread | peak frequencies |", "|---|---|---|---|---|---|"]
    marked = unsettled = False
    for i in ds["input"].values:
        for f in ds["fill"].values:
            if float(f) == 0.0:
                continue
            p = peak.sel(input=i, output=i, fill=f).values
            fr = f_peak.sel(input=i, output=i, fill=f).values
            ok = bool(settled.sel(input=i, output=i, fill=f).all())
            mid = float(np.median(p))
            spread = (p.max() - p.min()) / mid
            marked |= spread >= bound
            unsettled |= not ok
            rows.append(f"| {LABEL[i]}/{LABEL[i]} | {100 * float(f):g} % | {_fmt(mid)}{'' if ok else '‡'} | "
                        f"{_fmt(float(p.min()))}-{_fmt(float(p.max()))} | {100 * spread:.1f} %"
                        f"{' **>**' if spread >= bound else ''} | "
                        + (f"{fr.min():.4g} Hz |" if fr.min() == fr.max() else f"{fr.min():.4g}-{fr.max():.4g} Hz |"))
    rows += ["", f"Peaks over {n} packings of the particles (`seed` {', '.join(str(v) for v in ds['seed'].values)}): "
                 "each packing is another path of the bed to the resonant steps."]
    if marked:
        rows.append(f"**>** the packings' peaks spread by {100 * bound:g} % or more (the presets' "
                    "convergence bound): one packing's peak is one sample, the range is the result.")
    if unsettled:
        rows.append("‡ the peak's step did not settle within the longest dwell in at least one packing.")
    return "\n".join(rows)


def peak_settled(ds):
    """Whether the step at each peak settled (a stepped sine; True for a swept sine).

    Returns
    -------
    xarray.DataArray of bool, dims ``(*grid, fill, input, output)``
    """
    import xarray as xr

    _, f_peak = peak_amplification(ds)
    if "step_settled" not in ds:
        return xr.full_like(f_peak, True, dtype=bool)
    return ds["step_settled"].sel(frequency=f_peak).astype(bool).drop_vars("frequency")


def _measured(ds):
    """Where each case has a step (stored since refined steps; before, every frequency)."""
    import xarray as xr

    return ds["step_measured"] if "step_measured" in ds else xr.full_like(ds["step_settled"], True)


def _fmt(v):
    if v is None or not np.isfinite(v):
        return "n/a"
    return f"{v:.3g}" if v < 100 else f"{v:.0f}"


def summary_table(ds, grid_point: dict | None = None) -> str:
    """Markdown table of peak amplifications beside the paper's values.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`assemble`.
    grid_point : dict, optional
        Selection of the extra grid dimensions (default: their first values).
    """
    peak, f_peak = peak_amplification(ds)
    sel = {g: (grid_point or {}).get(g, ds[g].values[0]) for g in peak.dims
           if g not in ("fill", "input", "output")}
    peak, f_peak, settled = peak.sel(sel), f_peak.sel(sel), peak_settled(ds).sel(sel)
    inside = ds["within_envelope"].sel(sel) if "within_envelope" in ds else None
    overlap = ds["max_overlap_ratio"].sel(sel) if "max_overlap_ratio" in ds else None
    fills = [float(f) for f in ds["fill"].values]
    head = ["pair (fig.)"] + [f"{100 * f:g} %" for f in fills] + [
        "ours 25→93 %", "paper 25 %", "paper 93 %", "paper 25→93 %"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    inputs = set(ds["input"].values)
    unsettled = outside = overlapping = False
    for i, o in PAPER_PAIRS:
        if i not in inputs:
            continue
        vals = [float(peak.sel(input=i, output=o, fill=f)) for f in fills]
        fr = [float(f_peak.sel(input=i, output=o, fill=f)) for f in fills]
        ok = [bool(settled.sel(input=i, output=o, fill=f)) for f in fills]
        out = [inside is not None and not bool(inside.sel(input=i, fill=f)) for f in fills]
        deep = [overlap is not None and float(overlap.sel(input=i, fill=f)) > OVERLAP_BOUND for f in fills]
        cells = [f"{_fmt(v)} @ {x:.4g} Hz" + ("" if good or f == 0.0 else "‡") + ("§" if beyond else "")
                 + ("¶" if past else "") for v, x, good, f, beyond, past in zip(vals, fr, ok, fills, out, deep)]
        outside |= any(out)
        overlapping |= any(deep)
        unsettled |= not all(good for good, f in zip(ok, fills) if f > 0.0)
        ours = "n/a"
        if 0.25 in fills and 0.93 in fills:
            a, b = vals[fills.index(0.25)], vals[fills.index(0.93)]
            ours = f"{100 * (b / a - 1):+.0f} %"
        p25, p93 = PAPER_PEAKS[(i, o)]
        note = "*" if (i, o) == ("rz", "rz") else ""
        rows.append(f"| {LABEL[o]}/{LABEL[i]} ({PAPER_FIGURE[(i, o)]}) | " + " | ".join(cells)
                    + f" | {ours} | {_fmt(p25)}{note} | {_fmt(p93)} | {100 * (p93 / p25 - 1):+.0f} %{note} |")
    rows.append("")
    rows.append("Peak |H| = largest transmissibility magnitude in the sweep band (m/m or rad/rad), "
                "with its frequency. * the paper's 298.5 for θZ/θZ is without particles, not at 25 %.")
    if unsettled:
        rows.append("‡ the step of this peak did not settle within the longest dwell: the value is "
                    "the last estimate, not a steady state (`step_drift` says how far it still moved).")
    if outside:
        rows.append("§ beyond the operating envelope: in this case a bellows stroke or a flexure's "
                    "bending strain exceeds the design's limit (`max_stroke_m`, `max_flexure_strain`, "
                    "`within_envelope` in transmissibility.nc): a valid result of the linear-elastic "
                    "model, not an elastic state of the real isolator; lower the level.")
    if overlapping:
        rows.append(f"¶ a contact overlap in this case passed {100 * OVERLAP_BOUND:g} % of the particle radius "
                    f"(`max_overlap_ratio`), beyond the range where the softened Hertz contact is trusted: "
                    f"the particle modulus is too soft for these impacts.")
    if "step_settled" in ds:
        steps, has = ds["step_settled"].sel(sel), _measured(ds).sel(sel)
        for f in fills:
            s, m = steps.sel(fill=f), has.sel(fill=f)
            if not bool((s | ~m).all()):
                rows.append(f"At {100 * f:g} % fill {int((m & ~s).sum())} of {int(m.sum())} steps "
                            f"(inputs x steps) did "
                            f"not settle within the longest dwell; `step_settled`, `step_uncertainty` and "
                            f"`step_drift` in transmissibility.nc say which and by how much.")
    if "step_locked" in ds and bool(ds["step_locked"].sel(sel).any()):
        lock, has = ds["step_locked"].sel(sel), _measured(ds).sel(sel)
        counts = ", ".join(f"{100 * f:g} %: {int(lock.sel(fill=f).sum())} of {int(has.sel(fill=f).sum())}"
                           for f in fills if bool(lock.sel(fill=f).any()))
        rows.append(f"Steps computed from the locked bed's linear model, not simulated ({counts} steps, "
                    f"inputs x steps; `step_locked`): the input moves the cells vertically and the locked "
                    f"bed keeps their walls below the sleep limit, so the bed rides on its floor as a rigid "
                    f"added mass (docs/harness.md, Locked steps).")
    if 0.0 in fills and "exact" in ds and bool(ds["exact"].sel(sel).sel(fill=0.0).all()):
        refined = json.loads(ds.attrs.get("settings", "{}")).get("peak_resolution_hz", 0)
        where = (f"; its peaks are located to {EXACT_RESOLUTION_HZ:g} Hz by added steps." if refined
                 else "; between them its peak reaches about 1/(2 zeta) = 300.")
        rows.append("The 0 % column is exact, not simulated: without particles the steady state is "
                    "the linear model's (python-control, as `mgsp linear-frf`), here at the step "
                    "frequencies" + where)
    return "\n".join(rows)


# ---------------------------------------------------------------- files

def write_netcdf(ds, path) -> Path:
    """NetCDF (scipy engine, NETCDF3 64-bit offset); complex ``H`` as ``H_real``, ``H_imag``."""
    path = Path(path)
    out = ds.copy()
    out["H_real"] = out["H"].real.assign_attrs(out["H"].attrs)
    out["H_imag"] = out["H"].imag.assign_attrs(out["H"].attrs)
    out = out.drop_vars("H")
    tmp = path.with_name(path.name + ".tmp")
    out.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")
    tmp.replace(path)
    return path


def read_netcdf(path):
    """A Dataset written by :func:`write_netcdf`, with complex ``H`` restored."""
    import xarray as xr

    with xr.open_dataset(path, engine="scipy") as f:
        ds = f.load()
    ds["H"] = (ds["H_real"] + 1j * ds["H_imag"]).assign_attrs(ds["H_real"].attrs)
    ds = ds.drop_vars(["H_real", "H_imag"])
    for name in ("input", "output"):
        ds[name] = ds[name].astype(str)
    return ds


def write_csv(ds, path) -> Path:
    """Long-format CSV: grid values, fill, input, output, frequency_hz, magnitude, phase_deg, coherence."""
    path = Path(path)
    grid = [d for d in ds["H"].dims if d not in ("fill", "input", "output", "frequency")]
    H = ds["H"].transpose(*grid, "fill", "input", "output", "frequency")
    coh = ds["coherence"].transpose(*H.dims)
    f = ds["frequency"].values
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(grid + ["fill", "input", "output", "frequency_hz", "magnitude", "phase_deg", "coherence"])
        for idx in np.ndindex(*H.shape[:-1]):
            labels = [H[d].values[k] for d, k in zip(H.dims[:-1], idx)]
            h = H.values[idx]
            c = coh.values[idx]
            for k in np.flatnonzero(np.isfinite(h)):  # nan: the case has no step there
                w.writerow([str(x) for x in labels] + [f"{f[k]:.6g}", f"{abs(h[k]):.8g}",
                                                       f"{np.degrees(np.angle(h[k])):.5f}", f"{c[k]:.6f}"])
    return path


def write_linear_frf_csv(f_hz, h, input_axis: str, path) -> Path:
    """CSV of a linear transmissibility: ``freq_hz``, then ``<output>_mag`` and
    ``<output>_phase_deg`` for the six payload CM outputs; f_hz (n_f,) [Hz], h (6, n_f) complex."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["freq_hz"] + [f"{ax}_{c}" for ax in AXES for c in ("mag", "phase_deg")])
        for k in range(len(f_hz)):
            row = [f"{f_hz[k]:.9g}"]
            for i in range(6):
                row += [f"{abs(h[i, k]):.9g}", f"{np.degrees(np.angle(h[i, k])):.6f}"]
            w.writerow(row)
    return path


def write_uff58(ds, out_dir) -> list[Path]:
    """UFF58 transmissibility files (pyuff), one per fill fraction (and grid point).

    Reference node 1 = base centre, response node 2 = payload CM; directions 1-6 =
    +X, +Y, +Z, +RX, +RY, +RZ; function type 4 (FRF; pyuff does not write type 5,
    transmissibility, so ID line 1 says what it is), complex double. An evenly spaced
    frequency axis (a swept sine's bins) is written as start and increment, an uneven one (a
    stepped sine's steps) point by point (6 significant digits); each function holds its
    case's own steps. pyuff cannot write a
    one-point abscissa (it takes the increment from the first two points): with one
    frequency no file is written (:data:`UFF58_ONE_POINT_NOTE`).

    Returns
    -------
    list of Path
        The files written (empty with one frequency).
    """
    import pyuff

    f = ds["frequency"].values
    if f.size < 2:
        return []
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    grid = [d for d in ds["H"].dims if d not in ("fill", "input", "output", "frequency")]
    paths = []
    points = [dict(zip(grid, combo)) for combo in np.ndindex(*[ds.sizes[g] for g in grid])] or [{}]
    for point in points:
        sub = ds.isel(point) if point else ds
        tag = "".join(f"_{g}{ds[g].values[k]}" for g, k in point.items())
        for fill in sub["fill"].values:
            path = out_dir / f"transmissibility_fill{100 * float(fill):02.0f}{tag}.uff"
            if path.exists():
                path.unlink()
            sets = []
            for i in sub["input"].values:
                for o in sub["output"].values:
                    h = sub["H"].sel(fill=fill, input=i, output=o).values
                    has = np.isfinite(h)  # the case's own steps (refined peaks: a union axis)
                    h, x = h[has], f[has]
                    even = bool(np.allclose(np.diff(x), x[1] - x[0], rtol=1e-9, atol=0.0))
                    sets.append(pyuff.prepare_58(
                        binary=0, func_type=4, rsp_node=2, rsp_dir=AXES.index(o) + 1, ref_node=1,
                        ref_dir=AXES.index(i) + 1, data=h.astype(complex), x=x,
                        id1=f"MGSP transmissibility {o}/{i}", id2=f"fill fraction {float(fill):g}",
                        id3=ds.attrs.get("estimator", "")[:80], id4=ds.attrs.get("excitation", "")[:80],
                        id5="payload CM / base centre", abscissa_spacing=int(even), abscissa_spec_data_type=18,
                        ordinate_spec_data_type=8, orddenom_spec_data_type=8, ord_data_type=6,
                        num_pts=x.size, abscissa_min=float(x[0]),
                        abscissa_inc=float(x[1] - x[0]),
                        abscissa_axis_units_lab="Hz", ordinate_axis_units_lab="-"))
            uff = pyuff.UFF(str(path))
            uff.write_sets(sets, mode="overwrite")
            paths.append(path)
    return paths


def write_all(ds, out_dir) -> dict:
    """NetCDF, CSV, UFF58 and the Markdown table into out_dir; returns their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"netcdf": write_netcdf(ds, out_dir / "transmissibility.nc"),
             "csv": write_csv(ds, out_dir / "transmissibility.csv"),
             "uff58": write_uff58(ds, out_dir / "uff58")}
    table = out_dir / "summary.md"
    settings = json.loads(ds.attrs["settings"])
    wall = ds["wall_time_s"]
    if "level" in ds.dims:
        tables = []
        for v in ds["level"].values:
            tables += [f"## Level {float(v):g} ({ds['level'].attrs['long_name']})", "",
                       summary_table(ds, {"level": v}), ""]
        tables += ["## The damper over level", "", level_table(ds), ""]
    else:
        tables = [summary_table(ds), ""]
    if "modal_damping_ratio" in ds:
        tables += ["## Modal parameters of the direct peaks (LSCF)", "", modal_table(ds), ""]
    if "seed" in ds.dims and ds.sizes["seed"] > 1:
        tables += ["## Peaks over the packings of the particles", "", packings_table(ds), ""]
    if "tolerance_seed" in ds.dims and ds.sizes["tolerance_seed"] > 1:
        tables += ["## Cross-axis peaks over the tolerance draws", "", draws_table(ds), ""]
    text = [f"# Peak amplification: ours ({settings['preset']} preset) beside the paper's", "",
            *tables, f"- Excitation: {ds.attrs['excitation']}.",
            f"- Estimator: {ds.attrs['estimator']}.", f"- Rotational input: {ds.attrs['rotational_input']}.",
            f"- FMU parameters: {json.dumps(settings['parameters'])}"
            + (f"; grid {json.dumps(settings['grid'])}" if settings['grid'] else "") + ".",
            *_cells_line(ds),
            f"- Case wall time: total {float(wall.sum()):.0f} s, longest {float(wall.max()):.0f} s "
            f"(per-case times in transmissibility.nc, variable wall_time_s)."]
    if not paths["uff58"]:
        text.append(f"- {UFF58_ONE_POINT_NOTE}")
    table.write_text("\n".join(text) + "\n")
    paths["table"] = table
    return paths


def _cells_line(ds) -> list:
    """The summary's line of the representative cells each input's cases simulated (none
    without particles)."""
    if "representative_cells" not in ds:
        return []
    per_input = []
    for a in ds["input"].values:
        counts = sorted({int(c) for c in np.ravel(ds["representative_cells"].sel(input=a).values)
                         if np.isfinite(c)})
        if counts:
            per_input.append(f"{a} {', '.join(map(str, counts))}")
    return [f"- Representative cells simulated per input: {'; '.join(per_input)}."] if per_input else []


#: columns of the system CSV: name, (record, row) of :class:`harness.system.SystemRun`
_SYSTEM_COLUMNS = (
    ("drive_fz_n", "drive", 2), ("table_z_m", "table", 2), ("table_az_m_s2", "table", 14),
    ("table_ry_rad", "table", 4), ("table_ary_rad_s2", "table", 16), ("payload_z_m", "payload", 2),
    ("payload_az_m_s2", "payload", 14), ("payload_ry_rad", "payload", 4),
    ("payload_ary_rad_s2", "payload", 16), ("reaction_fz_n", "reaction", 2),
    ("reaction_my_nm", "reaction", 4),
)


def write_system_csv(run, path, every: int = 10) -> Path:
    """A system run (:class:`harness.system.SystemRun`) as CSV, every `every`-th communication
    point: time, drive force, the table's and the payload's vertical and pitch motion, the
    reaction, the interface power and work and the particles' dissipated energy (SI units,
    named in the header)."""
    k = slice(None, None, every)
    cols = {"time_s": run.time[k]}
    cols.update({name: getattr(run, rec)[row][k] for name, rec, row in _SYSTEM_COLUMNS})
    cols["interface_power_w"] = run.interface_power[k]
    cols["interface_work_j"] = run.interface_work[k]
    cols["particle_dissipated_energy_j"] = run.particle_dissipated_energy[k]
    path = Path(path)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(zip(*(np.asarray(v).tolist() for v in cols.values())))
    return path

"""Convergence study of a sweep preset: each fidelity setting changed on its own.

Starting from a preset (normally ``paper``), :data:`VARIANTS` change one setting each:
the representative cells doubled, the DEM time step halved, the particle modulus halved,
doubled and raised a decade (a slow dependence on the softened modulus hides inside a factor
of two), the duration doubled (a swept sine's sweep; a stepped sine's longest dwell, with its
settle tolerance halved so that the steps do dwell longer). Every variant is a full
:func:`harness.sweep.run_sweep` of the same fills and inputs in its own results directory (``out/<variant>/``, resumable
like any sweep). The measure is the peak amplification (largest ``|H|`` in the band) of
each direct pair (payload axis = input axis), compared with the base run:
``peak_variant / peak_base - 1``. Cross-axis pairs are not judged: in the symmetric,
isotropic design they are below 1 and set by round-off and particle noise, not by the
fidelity settings.

* :func:`variant_settings` -- the settings of every variant;
* :func:`run_convergence` -- run them and return the peaks as an xarray Dataset;
* :func:`convergence_table` -- Markdown: base peaks, each variant's relative change, the verdict.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from harness.case_design import auto_dem_time_step, fmu_design
from harness.presets import PEAK_BOUND, SweepSettings, apply_overrides
from mgsp_core.validation import InputError

__all__ = ["VARIANTS", "check_variants", "convergence_table", "run_convergence",
           "variant_settings"]

#: variant name -> what it changes
VARIANTS = {
    "cells_x2": "representative cells doubled (a case whose cells share one: the doubled count)",
    "dem_dt_half": "DEM time step halved",
    "step_half": "communication step halved (output_interval_s; stepped: and step_fh; with particles "
                 "the longest whole number of DEM steps within it)",
    "modulus_half": "particle Young's modulus halved",
    "modulus_x2": "particle Young's modulus doubled",
    "modulus_x10": "particle Young's modulus raised a decade",
    "duration_x2": "duration doubled (swept: the sweep, tail unchanged; stepped: the longest dwell, "
                   "with the settle tolerance halved)",
    "seed_plus_1": "another packing seed (the run-to-run spread, not a fidelity change)",
}
#: variants that measure the spread rather than change a fidelity setting
REFERENCE_VARIANTS = ("seed_plus_1",)


def check_variants(names) -> list:
    """`names` as a list if every one is in :data:`VARIANTS`, else :class:`InputError`."""
    names = list(names)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise InputError(f"--variants: unknown {', '.join(unknown)}; choose from {', '.join(VARIANTS)}")
    return names


def variant_settings(base: SweepSettings) -> dict:
    """``{"base": base, variant: settings}`` for every variant of :data:`VARIANTS`."""
    particles = fmu_design(base.parameters).particles
    modulus = particles.youngs_modulus_pa
    out = {"base": base}
    cells = {"representative_cells": 2 * particles.representative_cells}
    if base.alike_cells:
        cells["alike_cells"] = 0  # a case whose cells share fewer gets the doubled count too
    out["cells_x2"] = apply_overrides(base, cells)
    out["dem_dt_half"] = apply_overrides(base, {"dem_time_step": 0.5 * auto_dem_time_step(base.parameters)})
    # an explicitly set DEM step is kept; an automatic one follows the modulus
    step = {"output_interval_s": 0.5 * base.output_interval_s}
    if base.excitation == "stepped":
        step["step_fh"] = 0.5 * base.step_fh
    out["step_half"] = apply_overrides(base, step)
    out["modulus_half"] = apply_overrides(base, {"particle_youngs_modulus": 0.5 * modulus})
    out["modulus_x2"] = apply_overrides(base, {"particle_youngs_modulus": 2.0 * modulus})
    out["modulus_x10"] = apply_overrides(base, {"particle_youngs_modulus": 10.0 * modulus})
    if base.excitation == "swept":
        out["duration_x2"] = apply_overrides(base, {"sweep_duration_s": 2.0 * base.sweep_duration_s})
    else:
        out["duration_x2"] = apply_overrides(base, {"settle_tolerance": 0.5 * base.settle_tolerance,
                                                    "max_dwell_s": 2.0 * base.max_dwell_s})
    out["seed_plus_1"] = apply_overrides(base, {"seed": particles.seed + 1})
    return {k: dataclasses.replace(v, preset=f"{base.preset}/{k}" if k != "base" else base.preset)
            .validated() for k, v in out.items()}


def run_convergence(base: SweepSettings, out_dir, *, variants=None, scheduler=None, cache_dir=None,
                    progress=True):
    """Run the base and each variant; return their direct-pair peaks.

    Parameters
    ----------
    base : SweepSettings
        Validated settings of the run under study (its fills and inputs are the cases).
    out_dir : path
        One results directory per variant below it (resumable).
    variants : sequence of str, optional
        Subset of :data:`VARIANTS` (default all).

    Returns
    -------
    xarray.Dataset
        ``peak``, ``peak_frequency_hz`` and ``peak_settled`` (dims ``variant, fill, input``), ``wall_time_s``
        (sum of the variant's case times) and the settings of each variant in ``attrs``.
    """
    import xarray as xr

    from harness.results import assemble, peak_amplification, peak_settled
    from harness.sweep import run_sweep

    names = ["base"] + check_variants(variants if variants is not None else VARIANTS)
    all_settings = variant_settings(base)
    out_dir = Path(out_dir)
    peaks, freqs, settled, walls, elapsed = [], [], [], [], []
    for n in names:
        s = all_settings[n]
        t0 = time.perf_counter()
        ds = assemble(run_sweep(s, out_dir / n, scheduler=scheduler, cache_dir=cache_dir,
                                progress=progress), s)
        elapsed.append(time.perf_counter() - t0)
        pk, fpk = peak_amplification(ds)
        peaks.append(np.array([[float(pk.sel(fill=f, input=i, output=i)) for i in s.inputs]
                               for f in s.fills]))
        freqs.append(np.array([[float(fpk.sel(fill=f, input=i, output=i)) for i in s.inputs]
                               for f in s.fills]))
        ok = peak_settled(ds)
        settled.append(np.array([[bool(ok.sel(fill=f, input=i, output=i)) for i in s.inputs]
                                 for f in s.fills]))
        walls.append(float(ds["wall_time_s"].sum()))
    res = xr.Dataset(
        {"peak": (("variant", "fill", "input"), np.array(peaks), {"units": "1",
                  "long_name": "peak amplification of the direct pair"}),
         "peak_frequency_hz": (("variant", "fill", "input"), np.array(freqs), {"units": "Hz"}),
         "peak_settled": (("variant", "fill", "input"), np.array(settled), {
             "long_name": "the step of the peak settled (always true for a swept sine)"}),
         "wall_time_s": (("variant",), np.array(walls), {"long_name": "sum of case wall times"}),
         "elapsed_s": (("variant",), np.array(elapsed), {"long_name": "wall time of the run"})},
        coords={"variant": names, "fill": list(base.fills), "input": list(base.inputs)})
    res.attrs["settings"] = json.dumps({n: all_settings[n].to_dict() for n in names}, sort_keys=True)
    return res


def convergence_table(res, bound: float = PEAK_BOUND) -> str:
    """Markdown: base peaks and each variant's relative change; changes above `bound` marked."""
    from harness.results import LABEL

    names = [str(v) for v in res["variant"].values]
    head = ["fill", "pair", "base peak"] + [VARIANTS[n] for n in names[1:]]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    worst, spread = 0.0, 0.0
    for f in res["fill"].values:
        for i in res["input"].values:
            b = float(res["peak"].sel(variant="base", fill=f, input=i))
            fb = float(res["peak_frequency_hz"].sel(variant="base", fill=f, input=i))
            mark = {n: "" if _settled(res, n, f, i) else "‡" for n in names}
            cells = []
            for n in names[1:]:
                rel = float(res["peak"].sel(variant=n, fill=f, input=i)) / b - 1.0
                if float(f) > 0:
                    if n in REFERENCE_VARIANTS:
                        spread = max(spread, abs(rel))
                    else:
                        worst = max(worst, abs(rel))
                cells.append(f"{100 * rel:+.1f} %{mark[n]}" + (" **>**" if abs(rel) >= bound else ""))
            rows.append(f"| {100 * float(f):g} % | {LABEL[i]}/{LABEL[i]} | {b:.3g} @ {fb:.1f} Hz{mark['base']} | "
                        + " | ".join(cells) + " |")
    rows.append("")
    rows.append("Wall time (sum of case times) per run: " + ", ".join(
        f"{n} {float(res['wall_time_s'].sel(variant=n)):.0f} s" for n in names) + ".")
    verdict = "met" if worst < bound else "NOT met"
    rows.append(f"Largest change with particles over the fidelity variants: {100 * worst:.1f} % "
                f"(criterion < {100 * bound:g} %: {verdict}).")
    if any(n in REFERENCE_VARIANTS for n in names):
        rows.append(f"Largest change from another packing seed alone: {100 * spread:.1f} % (the "
                    f"run-to-run spread the fidelity changes are to be read against).")
    if "peak_settled" in res and not bool(
            res["peak_settled"].sel(fill=[f for f in res["fill"].values if f > 0]).all()):
        rows.append("‡ the peak's step did not settle within the longest dwell (a stepped sine): its "
                    "value is the last estimate, not a steady state.")
    rows.append("Zero-fill peaks, if listed, are not judged: the mode is barely damped "
                "(zeta = 1/600) and the linear reference gives them exactly.")
    return "\n".join(rows)


def _settled(res, variant, fill, axis) -> bool:
    """The peak's step settled (True where the Dataset predates the flag)."""
    if "peak_settled" not in res:
        return True
    return bool(res["peak_settled"].sel(variant=variant, fill=fill, input=axis))

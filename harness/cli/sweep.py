"""The ``mgsp sweep`` subcommand: the paper's fill-fraction sweep through the FMU.

``mgsp sweep`` runs the ``quick`` preset and writes ``results/`` (figures, summary table,
NetCDF, CSV, UFF58). Settings come from the preset, then a TOML file (``--config``), then
the command line; finished cases are kept in ``results/cases`` and a rerun skips them.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from harness.case_design import fmu_design
from harness.presets import (
    DIRECTIONS,
    ESTIMATORS,
    EXCITATIONS,
    FMU_PARAMETERS,
    LEVEL_KINDS,
    PRESETS,
    apply_overrides,
    load_toml,
    parse_assignment,
    preset,
)
from mgsp_core.interface import AXES
from mgsp_core.validation import check_integer, fail

__all__ = ["add_parser", "add_settings_arguments", "run", "settings_from_args"]


def _floats(text):
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _axes(text):
    return tuple(v.strip().lower() for v in text.split(",") if v.strip())


def add_settings_arguments(p) -> None:
    """The options that make SweepSettings (shared by ``sweep`` and ``convergence``)."""
    p.add_argument("--preset", default="quick", choices=sorted(PRESETS),
                   help="starting settings (default quick: < 10 min on 2 cores; paper: steady-state stepped sine)")
    p.add_argument("--config", metavar="TOML", help="settings file (field names as in docs/harness.md)")
    p.add_argument("--fills", type=_floats, help="fill fractions, comma-separated, each in 0-0.95")
    p.add_argument("--inputs", type=_axes, help=f"input axes, comma-separated, from {','.join(AXES)}")
    p.add_argument("--excitation", choices=EXCITATIONS,
                   help="swept (the paper's Eq. 7 swept sine) or stepped (steady-state stepped sine)")
    p.add_argument("--frequencies", type=_floats, dest="frequencies_hz",
                   help="step frequencies [Hz], comma-separated (stepped)")
    p.add_argument("--direction", choices=DIRECTIONS,
                   help="up (default): run the steps in ascending frequency; down: descending (stepped; "
                        "a particle damper's resonant steps depend on it)")
    p.add_argument("--settle", type=float, dest="settle_s", help="least settle time of each step [s] (stepped)")
    p.add_argument("--measure", type=float, dest="measure_s", help="measure window [s] (stepped)")
    p.add_argument("--tolerance", type=float, dest="settle_tolerance",
                   help="relative standard error and drift at which a step is settled (stepped; "
                        "0 = one window after --settle)")
    p.add_argument("--max-dwell", type=float, dest="max_dwell_s", help="longest dwell of a step [s] (stepped)")
    p.add_argument("--peak-resolution", type=float, dest="peak_resolution_hz",
                   help="add steps around each peak until it is located within this [Hz] (stepped; 0 = off)")
    p.add_argument("--step-runs", type=int, dest="step_runs",
                   help="run a case's steps as this many independent runs of contiguous steps, each from "
                        "rest, at once on the workers (stepped; one case then uses that many cores)")
    p.add_argument("--levels", type=_floats,
                   help="excitation levels, comma-separated: a dimension of the results (see --level-kind)")
    p.add_argument("--level-kind", choices=LEVEL_KINDS, dest="level_kind",
                   help="displacement: levels in m (translations) and rad (rotations); acceleration: "
                        "in g (rotations: at the top platform's rim)")
    p.add_argument("--f-start", type=float, help="sweep start frequency [Hz]")
    p.add_argument("--f-end", type=float, help="sweep end frequency [Hz] (below Nyquist of --output-interval)")
    p.add_argument("--duration", type=float, dest="sweep_duration_s", help="sweep duration [s]")
    p.add_argument("--tail", type=float, dest="tail_s", help="ring-down tail [s]")
    p.add_argument("--output-interval", type=float, dest="output_interval_s",
                   help="communication step = output interval [s] of a swept sine, and of a stepped sine's "
                        "top steps (a step at f runs at the longer 2e-3 / f, at most 1e-4 s); with particles "
                        "the longest whole number of DEM steps within it")
    p.add_argument("--estimator", choices=ESTIMATORS,
                   help="FRF estimator of a swept sine (default tfestimate = Welch H1, MATLAB defaults; "
                        "full-record = one rectangular segment)")
    p.add_argument("--segments", type=int, dest="n_segments", help="Welch segments of tfestimate (default 8)")
    p.add_argument("--jobs", type=int, help="local worker processes (default 2)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="any setting or FMU parameter, e.g. representative_cells=38 (repeatable)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the cases on this dask.distributed scheduler (e.g. tcp://host:8786)")
    p.add_argument("--cache", metavar="DIR", help="FMU cache directory (default: the cache root, $MGSP_CACHE or ~/.cache/mgsp)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``sweep`` on an argparse subparsers object."""
    p = subparsers.add_parser(
        "sweep", help="fill-fraction sweep through the FMU: the paper's FRFs, figures and table",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_settings_arguments(p)
    p.add_argument("--out", default="results", help="results directory (default results/)")
    p.add_argument("--grid", action="append", default=[], metavar="PARAM=V1,V2",
                   help=f"sweep a further FMU parameter ({', '.join(FMU_PARAMETERS)}) (repeatable)")
    p.add_argument("--draws", type=int,
                   help="Monte Carlo: N random builds of the design's tolerances (tolerance_seed 1..N as a "
                        "grid dimension; set them with --set leg_stiffness_tolerance=0.01 etc.)")
    p.add_argument("--dry-run", action="store_true", help="print the settings and cases, run nothing")
    p.set_defaults(func=run)
    return p


def settings_from_args(args):
    """The validated SweepSettings an argparse namespace asks for."""
    s = preset(args.preset)
    if args.config:
        s = apply_overrides(s, load_toml(args.config))
    direct = {}
    for name in ("fills", "inputs", "excitation", "frequencies_hz", "direction", "settle_s", "measure_s",
                 "settle_tolerance", "max_dwell_s", "peak_resolution_hz", "step_runs", "levels", "level_kind", "f_start",
                 "f_end", "sweep_duration_s", "tail_s", "output_interval_s", "estimator", "n_segments",
                 "jobs"):
        v = getattr(args, name, None)
        if v is not None:
            direct[name] = v
    for text in args.set:
        k, v = parse_assignment(text)
        direct[k] = v
    grid = {}
    for text in getattr(args, "grid", []):
        k, v = parse_assignment(text)
        grid[k] = v if isinstance(v, list) else (v if not isinstance(v, str) else v.split(","))
    draws = getattr(args, "draws", None)
    if draws is not None:
        check_integer("--draws", draws, 1)
        grid["tolerance_seed"] = list(range(1, draws + 1))
    if grid:
        direct["grid"] = grid
    settings = apply_overrides(s, direct).validated()
    if draws is not None:
        d = fmu_design({**settings.parameters, "tolerance_seed": 1}).deviations
        if not any((d.leg_stiffness_std, d.joint_position_std_m, d.cm_offset_std_m, d.inertia_product_std_kgm2)):
            fail("--draws", draws, "needs a tolerance > 0 to draw from: e.g. --set leg_stiffness_tolerance=0.01, "
                                   "joint_position_tolerance, cm_offset_tolerance, inertia_product_tolerance")
    return settings


def run(args) -> int:
    """Run the sweep an argparse namespace describes; 0 on success, 2 on a bad setting."""
    from harness.sweep import cases

    settings = settings_from_args(args)
    grid = cases(settings)
    if args.dry_run:
        print(settings.to_dict())
        for c in grid:
            print(c.name())
        return 0
    from harness.figures import paper_figures
    from harness.results import assemble, with_modal_parameters, write_all
    from harness.sweep import run_sweep

    out = Path(args.out)
    t0 = time.perf_counter()
    print(f"mgsp sweep: {len(grid)} cases ({settings.preset} preset) -> {out}/", file=sys.stderr)
    results = run_sweep(settings, out, scheduler=args.scheduler, cache_dir=args.cache,
                        progress=not args.no_progress)
    ds = with_modal_parameters(assemble(results, settings))
    paths = write_all(ds, out)
    figs = paper_figures(ds, out / "figures")
    print(paths["table"].read_text())
    print(f"\nwrote {paths['table']}, {paths['netcdf']}, {paths['csv']}, {len(paths['uff58'])} UFF58 "
          f"files and {len(figs)} figures in {out / 'figures'} ({time.perf_counter() - t0:.0f} s)",
          file=sys.stderr)
    return 0

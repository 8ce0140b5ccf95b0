"""The ``mgsp convergence`` subcommand: is a preset converged?

Runs the preset (default ``paper``) and each one-at-a-time fidelity change of
:data:`harness.convergence.VARIANTS` on the chosen fills and inputs, each into
``OUT/<variant>/`` (resumable like any sweep), and writes ``OUT/convergence.md`` (the
table) and ``OUT/convergence.nc`` (the peaks). Criterion: every direct-pair peak with
particles changes by less than ``--bound`` (default 5 %).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.cli.sweep import add_settings_arguments, settings_from_args
from mgsp_core.validation import check_range

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``convergence`` on an argparse subparsers object."""
    from harness.convergence import VARIANTS
    from harness.presets import PEAK_BOUND

    p = subparsers.add_parser("convergence", help="one-at-a-time fidelity changes of a preset: "
                              "do the peak amplifications move?", description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_settings_arguments(p)
    p.set_defaults(preset="paper")
    p.add_argument("--variants", default=",".join(VARIANTS),
                   help=f"comma-separated subset of {','.join(VARIANTS)} (default all)")
    p.add_argument("--bound", type=float, default=PEAK_BOUND,
                   help=f"largest allowed relative change (default {PEAK_BOUND:g})")
    p.add_argument("--out", default="results-convergence", help="output directory")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run the study an argparse namespace describes; 0 on success, 2 on a bad setting."""
    from harness.convergence import check_variants, convergence_table, run_convergence

    variants = check_variants(v.strip() for v in args.variants.split(",") if v.strip())
    check_range("--bound", args.bound, 0.0, 1.0, lo_open=True, hi_open=True)
    base = settings_from_args(args)
    out = Path(args.out)
    res = run_convergence(base, out, variants=variants, scheduler=args.scheduler,
                          cache_dir=args.cache, progress=not args.no_progress)
    table = convergence_table(res, args.bound)
    out.mkdir(parents=True, exist_ok=True)
    (out / "convergence.md").write_text(f"# Convergence of the {base.preset} preset\n\n{table}\n")
    res.to_netcdf(out / "convergence.nc", engine="scipy")
    print(table)
    print(f"\nwrote {out / 'convergence.md'} and {out / 'convergence.nc'}", file=sys.stderr)
    return 0

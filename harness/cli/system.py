"""``mgsp system``: the MGSP FMU on a shaker table, two-way coupled, run by libcosim.

    mgsp system [PATH] [--out DIR] [--stop-time T_S] [--step H_S] [--set COMPONENT.NAME=VALUE]
                [--cache DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "system", help="the isolator on a shaker table, co-simulated with libcosim from an SSP file",
        description="Builds the example's FMUs (shaker drive, shaker table, MGSP) next to a copy of "
                    "its SystemStructure.ssd in --out, runs it with libcosim and writes system.png "
                    "(payload and table response, interface power) and system.csv. See docs/system.md.")
    p.add_argument("path", nargs="?", help="folder with SystemStructure.ssd (default: the shipped "
                   "examples/system)")
    p.add_argument("--out", default="results/system", help="output folder (default results/system)")
    p.add_argument("--stop-time", type=float, default=0.3, metavar="T_S", help="end time [s] (default 0.3)")
    p.add_argument("--step", type=float, default=1e-4, metavar="H_S",
                   help="communication step [s] (default 1e-4)")
    p.add_argument("--set", action="append", default=[], metavar="COMPONENT.NAME=VALUE",
                   help="override a start value of the SSD, e.g. mgsp.fill_fraction=0 or drive.frequency=50 "
                        "(repeatable)")
    p.add_argument("--cache", metavar="DIR", help="cache root for MGSP.fmu (default $MGSP_CACHE)")
    p.set_defaults(func=run)
    return p


def _overrides(items: list[str]) -> dict:
    from mgsp_core.validation import fail

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            fail("--set", item, "must be COMPONENT.NAME=VALUE, e.g. drive.frequency=50")
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def run(args) -> int:
    from harness.figures import plot_system
    from harness.results import write_system_csv
    from harness.system import default_example, libcosimpy_modules, prepare_system, run_system

    try:
        libcosimpy_modules()
    except ImportError as exc:  # an optional dependency: one line that names the fix
        print(f"mgsp system: error: {exc}", file=sys.stderr)
        return 1
    overrides = _overrides(args.set)
    example = Path(args.path) if args.path else default_example()
    out = Path(args.out)
    t0 = time.perf_counter()
    ssd = prepare_system(example, out, args.cache)
    res = run_system(ssd, args.stop_time, args.step, overrides)
    png = plot_system(res, out / "system.png")
    csv_path = write_system_csv(res, out / "system.csv")
    print(f"simulated {args.stop_time:g} s in steps of {args.step:g} s: {res.wall_time_s:.1f} s in libcosim, "
          f"{time.perf_counter() - t0:.1f} s in all")
    print(f"work done by the table on the isolator {res.interface_work[-1]:.4g} J, dissipated by the "
          f"particles {res.particle_dissipated_energy[-1]:.4g} J")
    print(f"wrote {png} and {csv_path}; the runnable system (SSD and FMUs) is in {out}")
    return 0

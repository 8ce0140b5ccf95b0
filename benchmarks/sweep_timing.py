"""Wall time of ``mgsp sweep`` and how it divides between cases.

    python benchmarks/sweep_timing.py                      # run the quick preset into results/
    python benchmarks/sweep_timing.py --preset paper --out results-paper
    python benchmarks/sweep_timing.py --report results     # only report a finished results dir

Prints the total wall time of the command, then the per-case wall time (simulation inside
the worker, FMU initialisation and particle settling included) by fill fraction and input,
and each fill's share: the next step in speed is the largest share. Cases already on disk
are not rerun (delete ``OUT/cases`` for a cold timing).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path


def report(out: Path) -> None:
    from harness.results import read_netcdf

    ds = read_netcdf(out / "transmissibility.nc")
    s = json.loads(ds.attrs["settings"])
    wall = ds["wall_time_s"]
    for g in [d for d in wall.dims if d not in ("fill", "input")]:
        wall = wall.sum(g)
    total = float(wall.sum())
    simulated = ds["simulated_s"]
    print(f"preset {s['preset']}: {wall.size} cases, sum of case wall times {total:.0f} s "
          f"({s['jobs']} local workers), {float(simulated.min()):.3g}-{float(simulated.max()):.3g} s "
          f"simulated per case")
    print("case wall time [s]")
    print("fill    " + "".join(f"{i:>9}" for i in wall["input"].values) + "     share")
    for f in wall["fill"].values:
        row = wall.sel(fill=f)
        print(f"{100 * float(f):5.0f} % " + "".join(f"{float(v):9.1f}" for v in row.values)
              + f"   {100 * float(row.sum()) / total:6.1f} %")
    for g in [d for d in simulated.dims if d not in ("fill", "input")]:
        simulated = simulated.max(g)
    print("simulated time per case [s] (a stepped sine dwells until steady)")
    for f in simulated["fill"].values:
        print(f"{100 * float(f):5.0f} % " + "".join(f"{float(v):9.1f}" for v in simulated.sel(fill=f).values))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="quick")
    p.add_argument("--out", default="results")
    p.add_argument("--report", metavar="DIR", help="only report this finished results directory")
    p.add_argument("extra", nargs="*", help="further mgsp sweep options (after --)")
    a = p.parse_args(argv)
    if a.report:
        report(Path(a.report))
        return 0
    t0 = time.perf_counter()
    rc = subprocess.call([sys.executable, "-m", "harness.cli", "sweep", "--preset", a.preset,
                          "--out", a.out, "--no-progress", *a.extra])
    print(f"mgsp sweep --preset {a.preset}: wall time {time.perf_counter() - t0:.0f} s (exit {rc})")
    if rc == 0:
        report(Path(a.out))
    return rc


if __name__ == "__main__":
    raise SystemExit(main())

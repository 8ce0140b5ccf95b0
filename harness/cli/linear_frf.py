"""``mgsp linear-frf``: the exact linear (no particles) transmissibility from one base axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mgsp_core.interface import AXES
from mgsp_core.validation import fail

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    lf = subparsers.add_parser("linear-frf", help="linear (no particle) transmissibility from one base axis")
    lf.add_argument("--input", required=True, choices=AXES, help="base input axis")
    lf.add_argument("--fmin", type=float, default=5.0, help="lowest frequency [Hz] (default 5)")
    lf.add_argument("--fmax", type=float, default=300.0, help="highest frequency [Hz] (default 300)")
    lf.add_argument("--points", type=int, default=4000, help="log-spaced frequencies (default 4000)")
    lf.add_argument("--config", help="design TOML file (default: the built-in design)")
    lf.add_argument("--free", default="", help="base axes left free (comma-separated, e.g. z for the paper's "
                                               "thetaX test): a massless base the reaction cannot push there")
    lf.add_argument("--out", required=True, help="output directory for the CSV and PNG")
    lf.set_defaults(func=run)
    return lf


def run(args) -> int:
    from harness.figures import plot_transmissibility
    from harness.results import write_linear_frf_csv
    from mgsp_core.config import default_design, load_design
    from mgsp_core.structure.linear import free_base_transmissibility, transmissibility
    from mgsp_core.structure.modal import reduced_model

    if not 0 < args.fmin < args.fmax:
        fail("--fmin", args.fmin, f"need 0 < fmin < fmax = {args.fmax:g} Hz")
    if args.points < 2:
        fail("--points", args.points, "must be >= 2")
    free = [a.strip().lower() for a in args.free.split(",") if a.strip()]
    for a in free:
        if a not in AXES or a == args.input:
            fail("--free", args.free, f"give base axes from {', '.join(AXES)} other than the input {args.input}")
    design = load_design(args.config) if args.config else default_design()
    f = np.geomspace(args.fmin, args.fmax, args.points)
    rm = reduced_model(design)
    h = (free_base_transmissibility(rm, f, [AXES.index(a) for a in free]) if free
         else transmissibility(rm, f))[:, AXES.index(args.input), :]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = write_linear_frf_csv(f, h, args.input, out / f"linear_frf_{args.input}.csv")
    png = out / f"linear_frf_{args.input}.png"
    plot_transmissibility(f, {f"{ax}/{args.input}": h[i] for i, ax in enumerate(AXES)},
                          f"Linear reference, base {args.input} input (no particles)"
                          + (f", base {', '.join(free)} free" if free else ""), png,
                          ylabel="|payload CM / base| [m/m, rad/rad, m/rad, rad/m]")
    print(f"wrote {csv_path} and {png}")
    return 0

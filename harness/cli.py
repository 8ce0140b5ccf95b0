"""The ``mgsp`` command line: a small front end over the library's functions."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from mgsp_core.config import ConfigError, Design, default_design, load_design, save_design

from harness import convergence_command, sweep_command

AXES = ("x", "y", "z", "rx", "ry", "rz")


def _design(args) -> Design:
    return load_design(args.config) if args.config else default_design()


def _cmd_design(args) -> int:
    from mgsp_core.isotropy import solve_design
    from mgsp_core.report import design_summary

    design = _design(args)
    if args.solve:
        design = solve_design(design, model="fe")
    if args.save:
        save_design(design, args.save)
    s = design_summary(design)
    if args.json:
        json.dump(s, sys.stdout, indent=2)
        print()
        return 0
    g = design.geometry
    print(f"MGSP design{' (solved for isotropy, FE model)' if args.solve else ''}")
    print(f"  platform separation H = {g.height_m * 1e3:.3f} mm (base joints z = 0, top joints z = H)")
    for i, grp in enumerate(g.groups):
        print(f"  group {i}: top radius {grp.top_radius_m * 1e3:.3f} mm, base radius "
              f"{grp.base_radius_m * 1e3:.3f} mm, offset {np.degrees(grp.offset_rad):+.3f} deg, "
              f"rotation {np.degrees(grp.rotation_rad):.1f} deg, bellows axial stiffness "
              f"{grp.axial_stiffness_n_per_m / 1e3:.3f} kN/m")
    b = s["suspended"]
    print(f"  suspended body: {b['mass_kg']:.4f} kg, CM z = {b['cm_m'][2] * 1e3:.3f} mm")
    for model in ("ideal", "fe"):
        f = s["natural_frequencies_hz"][model]
        label = "ideal-joint" if model == "ideal" else "finite-element"
        print(f"  {label} model: DII = {s['dii'][model]:.5f}")
        print("    natural frequencies [Hz]: " + ", ".join(f"{x:.3f}" for x in f))
        for i, text in enumerate(s["modes"][model]):
            print(f"    mode {i + 1} ({f[i]:.3f} Hz): {text}")
    print(f"  reduced model: {s['kept_modes']} modes up to {s['cutoff_hz']:g} Hz")
    return 0


def _cmd_linear_frf(args) -> int:
    from harness.plots import plot_transmissibility
    from mgsp_core.linear import transmissibility
    from mgsp_core.modal import reduced_model

    if not 0 < args.fmin < args.fmax:
        raise ConfigError(f"--fmin {args.fmin:g}, --fmax {args.fmax:g}: need 0 < fmin < fmax [Hz]")
    if args.points < 2:
        raise ConfigError(f"--points {args.points}: must be >= 2")
    design = _design(args)
    j = AXES.index(args.input)
    f = np.geomspace(args.fmin, args.fmax, args.points)
    h = transmissibility(reduced_model(design), f)[:, j, :]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / f"linear_frf_{args.input}.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["freq_hz"] + [f"{ax}_{c}" for ax in AXES for c in ("mag", "phase_deg")])
        for k in range(f.size):
            row = [f"{f[k]:.9g}"]
            for i in range(6):
                row += [f"{abs(h[i, k]):.9g}", f"{np.degrees(np.angle(h[i, k])):.6f}"]
            w.writerow(row)
    png = out / f"linear_frf_{args.input}.png"
    plot_transmissibility(f, {f"{ax}/{args.input}": h[i] for i, ax in enumerate(AXES)},
                          f"Linear reference, base {args.input} input (no particles)", png,
                          ylabel="|payload CM / base| [m/m, rad/rad, m/rad, rad/m]")
    print(f"wrote {csv_path} and {png}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mgsp", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("design", help="geometry, leg stiffness, natural frequencies and DII of a design")
    d.add_argument("--config", help="design TOML file (default: the built-in design)")
    d.add_argument("--solve", action="store_true", help="solve geometry and leg stiffness for isotropy (FE model)")
    d.add_argument("--save", metavar="FILE", help="write the (solved) design to this TOML file")
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    d.set_defaults(func=_cmd_design)
    lf = sub.add_parser("linear-frf", help="linear (no particle) transmissibility from one base axis")
    lf.add_argument("--input", required=True, choices=AXES, help="base input axis")
    lf.add_argument("--fmin", type=float, default=5.0, help="lowest frequency [Hz] (default 5)")
    lf.add_argument("--fmax", type=float, default=300.0, help="highest frequency [Hz] (default 300)")
    lf.add_argument("--points", type=int, default=4000, help="log-spaced frequencies (default 4000)")
    lf.add_argument("--config", help="design TOML file (default: the built-in design)")
    lf.add_argument("--out", required=True, help="output directory for the CSV and PNG")
    lf.set_defaults(func=_cmd_linear_frf)
    from harness import cell_command

    cell_command.add_parser(sub)
    sweep_command.add_parser(sub)
    convergence_command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"mgsp {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())

"""``mgsp design``: the design summary (geometry, leg stiffnesses, frequencies, DII)."""

from __future__ import annotations

import json
import sys

import numpy as np

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    d = subparsers.add_parser("design", help="geometry, leg stiffness, natural frequencies and DII of a design")
    d.add_argument("--config", help="design TOML file (default: the built-in design)")
    d.add_argument("--solve", action="store_true", help="solve geometry and leg stiffness for isotropy (FE model)")
    d.add_argument("--save", metavar="FILE", help="write the (solved) design to this TOML file")
    d.add_argument("--json", action="store_true", help="print the summary as JSON")
    d.set_defaults(func=run)
    return d


def run(args) -> int:
    from mgsp_core.config import default_design, load_design, save_design
    from mgsp_core.structure.isotropy import solve_design
    from mgsp_core.structure.summary import design_summary

    design = load_design(args.config) if args.config else default_design()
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

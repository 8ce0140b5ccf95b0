"""``mgsp cell``: the shaken particle-damper cell experiment.

    mgsp cell --fill PHI --axis {z,x} --amplitude A_M --frequency F_HZ --duration T_S
              [--cells N] [--config FILE] [--json] [--plot FILE]
"""

from __future__ import annotations

import argparse
import json

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "cell", help="shake one honeycomb cell (or a patch) filled with particles",
        description="The standard particle-damper experiment: walls shaken sinusoidally; "
                    "prints the mean dissipated power, the energy ledger and the loss factor.")
    p.add_argument("--fill", type=float, required=True, metavar="PHI",
                   help="fill fraction, filled height / cell height, 0 to 0.95")
    p.add_argument("--axis", choices=("z", "x"), default="z", help="shaking direction")
    p.add_argument("--amplitude", type=float, required=True, metavar="A_M",
                   help="displacement amplitude [m]")
    p.add_argument("--frequency", type=float, required=True, metavar="F_HZ",
                   help="frequency [Hz]")
    p.add_argument("--duration", type=float, required=True, metavar="T_S", help="duration [s]")
    p.add_argument("--cells", type=int, default=1, metavar="N", help="cells in the patch")
    p.add_argument("--config", metavar="FILE", help="design TOML (default: the built-in design)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", metavar="FILE", help="write an energy-over-time figure")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from harness.figures import plot_cell_energy
    from mgsp_core.config import default_design, load_design
    from mgsp_core.particles.cell_experiment import CellExperiment, run_cell_experiment

    design = load_design(args.config) if args.config else default_design()
    exp = CellExperiment(fill_fraction=args.fill, axis=args.axis, amplitude_m=args.amplitude,
                         frequency_hz=args.frequency, duration_s=args.duration, cells=args.cells)
    res = run_cell_experiment(design, exp)
    if args.plot:
        plot_cell_energy(res, args.plot)
    if args.json:
        print(json.dumps(res.to_json(), indent=2))
        return 0
    led = res.to_json()["ledger"]
    s = res.settings
    print(f"{s['particles']} particles in {exp.cells} cell(s), fill {exp.fill_fraction:g} "
          f"(bed height {res.bed_height_m * 1e3:.2f} mm, solid fraction {res.solid_fraction:.3f}), "
          f"dt = {s['time_step_s']:.3g} s")
    print(f"mean dissipated power (second half): {res.mean_dissipated_power_w:.6g} W")
    print(f"effective loss factor:               {res.loss_factor:.4g}")
    print("energy ledger [J]:")
    print(f"  work put in by the walls     {led['input_work_j']:.6e}")
    print(f"  dissipated, normal           {led['dissipated_normal_j']:.6e}")
    print(f"  dissipated, tangential       {led['dissipated_tangential_j']:.6e}")
    print(f"  dissipated, rolling          {led['dissipated_rolling_j']:.6e}")
    print(f"  change of particle energy    {led['particle_energy_change_j']:.6e}")
    rel = res.ledger_residual_j / led["input_work_j"] if led["input_work_j"] else 0.0
    print(f"  residual                     {res.ledger_residual_j:.3e} ({rel:.2e} of the input)")
    print(f"performance: {res.particle_steps} particle-steps in {res.wall_time_s:.3f} s "
          f"({res.particle_steps / max(res.wall_time_s, 1e-12):.3g} per s, compilation excluded)")
    return 0


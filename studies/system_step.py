"""How long may the communication step of the explicit table-isolator coupling be?

    python studies/system_step.py [--out DIR]      # about 5 min on one core

The shipped system (examples/system: shaker drive, shaker table, MGSP FMU at zero fill) is
run through libcosim at communication steps from 50 us to 5 ms, with the table's forces
extrapolated linearly (``table.extrapolation = 1``, the default) and held (0):

* accuracy: a 20 N vertical sine at the two vertical coupled modes, isolator damping 0.02,
  2.5 s (raised-cosine onset 0.5 s); the complex amplitude of the payload's and the table's
  vertical acceleration over the last 0.5 s against python-control's interconnection of the
  same linear models (:func:`mgsp_core.structure.linear.coupled_system`);
* stability: the same drive at the lower coupled mode with the design's own damping (1/600),
  4 s; the run is unstable if the payload's vertical acceleration over the last 0.5 s exceeds
  ten times python-control's steady amplitude (or is not finite).

Prints one line per run and a Markdown table (docs/studies/system-step.md holds a run).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

from harness.system import prepare_system, run_system
from mgsp_core.config import default_design
from mgsp_core.structure.linear import coupled_system, frequency_response
from mgsp_core.structure.modal import reduced_model
from mgsp_core.structure.table import ShakerTable, table_modes

STEPS_S = (5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3)
AMP_N = 20.0
ROWS = {"payload_az": ("payload", 14, 14), "table_az": ("table", 14, 24 + 14)}


def coupled(zeta):
    d = default_design()
    d = dataclasses.replace(d, structure=dataclasses.replace(d.structure, damping_ratio=zeta))
    sys_ = coupled_system(reduced_model(d), table_modes(ShakerTable()))
    ev = np.linalg.eigvals(sys_.A)
    return sys_, np.sort(np.abs(ev[ev.imag > 0]) / (2 * math.pi))


def phasor(t, y, f_hz):
    w = 2 * math.pi * f_hz
    c = np.linalg.lstsq(np.column_stack([np.sin(w * t), np.cos(w * t)]), y, rcond=None)[0]
    return c[0] + 1j * c[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", help="folder for the prepared system (default: a temporary one)")
    args = p.parse_args(argv)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="mgsp-system-step-"))
    ssd = prepare_system(Path(__file__).resolve().parents[1] / "examples" / "system", out)
    acc_sys, acc_f = coupled(0.02)
    stab_sys, stab_f = coupled(1 / 600)
    modes = {name: float(acc_f[np.argmin(np.abs(acc_f - near))]) for name, near in (("lower", 27.0), ("upper", 50.0))}
    f_stab = float(stab_f[np.argmin(np.abs(stab_f - 27.0))])
    print(f"coupled natural frequencies (zeta 0.02) [Hz]: {np.round(acc_f[:12], 2).tolist()}")
    print(f"table alone [Hz]: {np.round(table_modes(ShakerTable()).frequencies_hz, 2).tolist()}")
    table = []
    for ext in (1, 0):
        for h in STEPS_S:
            row = {"extrapolation": ext, "h": h}
            for name, f_hz in modes.items():
                run = run_system(ssd, 2.5, h, {"mgsp.fill_fraction": 0.0, "mgsp.structural_damping_ratio": 0.02,
                                               "drive.amplitude_z": AMP_N, "drive.frequency": f_hz,
                                               "drive.ramp_time": 0.5, "table.extrapolation": ext})
                ref = AMP_N * frequency_response(acc_sys, [f_hz])[:, 2, 0]
                w = run.time > 2.0
                errs = []
                for rec, k, kr in ROWS.values():
                    y = getattr(run, rec)[k]
                    errs.append(abs(phasor(run.time[w], y[w], f_hz) / ref[kr] - 1) if np.all(np.isfinite(y))
                                else math.inf)
                row[name] = max(errs)
                row[f"{name}_wall"] = run.wall_time_s
            run = run_system(ssd, 4.0, h, {"mgsp.fill_fraction": 0.0, "drive.amplitude_z": AMP_N,
                                           "drive.frequency": f_stab, "drive.ramp_time": 0.5,
                                           "table.extrapolation": ext})
            steady = AMP_N * abs(frequency_response(stab_sys, [f_stab])[14, 2, 0])
            late = run.payload[14][run.time > 3.5]
            ratio = float(np.abs(late).max() / steady) if np.all(np.isfinite(late)) else math.inf
            row["stable"] = ratio < 10
            row["ratio"] = ratio
            table.append(row)
            print(f"extrapolation {ext} h {h:g} s: error at {modes['lower']:.2f} Hz {100 * row['lower']:.3g} %, "
                  f"at {modes['upper']:.2f} Hz {100 * row['upper']:.3g} %; zeta 1/600 at {f_stab:.2f} Hz: "
                  f"late peak / steady {ratio:.3g} ({'stable' if row['stable'] else 'UNSTABLE'})", flush=True)
    print("\n| extrapolation | h [s] | f_upper h | error at lower mode | error at upper mode | stability (peak/steady) |")
    print("|---|---|---|---|---|---|")
    for r in table:
        print(f"| {'linear' if r['extrapolation'] else 'hold'} | {r['h']:g} | {modes['upper'] * r['h']:.3g} | "
              f"{100 * r['lower']:.3g} % | {100 * r['upper']:.3g} % | "
              f"{'stable' if r['stable'] else 'unstable'} ({r['ratio']:.3g}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

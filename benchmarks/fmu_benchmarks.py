"""FMU speed: start-up (warm and cold numba cache), per-step overhead at zero fill through fmpy,
particle throughput inside the FMU against the bare DEM kernel on the same bed, and wall
seconds per simulated second at the FMU's defaults under a 30 Hz, 1e-4 m base Z sine and, at
micro-vibration level, a 10 Hz, 1e-5 m (4 mg) base Z or X sine over 0.3 s.

    python benchmarks/fmu_benchmarks.py [--repeats 5] [--fill 0.5] [--cells N] [--json FILE]

Medians and spreads (min-max) over repeats; the machine is shared, so read ratios measured
in the same run rather than absolute figures. Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STARTUP = r"""
import sys, time, json
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
fmu, fill, cells = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
md = read_model_description(fmu); d = extract(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
t0 = time.perf_counter()
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode()
s.setReal([vr["fill_fraction"]], [fill]); s.setInteger([vr["representative_cells"]], [cells])
s.exitInitializationMode()
s.doStep(0.0, 1e-4)
print(json.dumps({"startup_s": time.perf_counter() - t0}))
"""


def stats(xs):
    xs = sorted(xs)
    return {"median": statistics.median(xs), "min": xs[0], "max": xs[-1], "n": len(xs)}


def startup(fmu: Path, fill: float, cells: int, repeats: int, cold: bool) -> dict:
    """Instantiate + initialise + first step in a fresh process [s]."""
    out = []
    for _ in range(repeats):
        env = dict(os.environ)
        with tempfile.TemporaryDirectory() as tmp:
            if cold:
                env["NUMBA_CACHE_DIR"] = tmp
                env["HOME"] = tmp  # also a fresh copy of the bundled package and packings
            r = subprocess.run([sys.executable, "-c", STARTUP, str(fmu), str(fill), str(cells)],
                               capture_output=True, text=True, env=env, check=True)
        out.append(json.loads(r.stdout.strip().splitlines()[-1])["startup_s"])
    return stats(out)


def step_overhead(fmu: Path, repeats: int, n: int = 20000) -> dict:
    """Zero fill through fmpy's FMU2Slave: setReal (18 inputs), doStep, getReal (6) [us/step];
    and simulate_fmu with a structured input and an explicit output_interval."""
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    d = extract(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [vr[f"base_{k}{a}"] for k in ("", "v", "a") for a in ("x", "y", "z", "rx", "ry", "rz")]
    outs = [vr[f"payload_{a}"] for a in ("x", "y", "z", "rx", "ry", "rz")]
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="o")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    h = 1e-4
    vals = [0.0] * 18
    per_step = []
    t = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(n):
            vals[2] = 1e-6 * np.sin(188.0 * t)
            s.setReal(ins, vals)
            s.doStep(t, h)
            s.getReal(outs)
            t += h
        per_step.append((time.perf_counter() - t0) / n * 1e6)
    s.terminate()
    s.freeInstance()
    sim = []
    tt = np.arange(n + 1) * h
    sig = np.zeros(tt.size, dtype=[("time", float)] + [(f"base_{k}z", float) for k in ("", "v", "a")])
    sig["time"] = tt
    sig["base_z"] = 1e-6 * np.sin(188.0 * tt)
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate_fmu(fmu, stop_time=tt[-1], output_interval=h, input=sig,
                     output=["payload_z"], fmi_call_logger=None)
        sim.append((time.perf_counter() - t0) / n * 1e6)
    return {"fmu2slave_us_per_step": stats(per_step), "simulate_fmu_us_per_step_incl_startup": stats(sim)}


def particle_throughput(fmu: Path, fill: float, cells: int, repeats: int, n_steps: int = 50) -> dict:
    """Particle-steps per second inside the FMU (coupled, through fmpy) and of the bare DEM kernel
    (mgsp_core.particles.kernels.shake_run) on a bed of the same design, fill and cells."""
    import dataclasses

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from mgsp_core.config import default_design
    from mgsp_core.particles import kernels as dk
    from mgsp_core.particles.bed import bed_from_design
    from mgsp_core.particles.cell_experiment import shake

    md = read_model_description(fmu)
    d = extract(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="p")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["fill_fraction"]], [fill])
    s.setInteger([vr["representative_cells"]], [cells])
    s.exitInitializationMode()
    design = default_design()
    design = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=fill, representative_cells=cells))
    bed = bed_from_design(design)
    n_part = bed.n_particles
    h = 1e-4
    n_sub = int(np.ceil(h / bed.dt - 1e-9))
    fmu_rates, bare_rates = [], []
    t = 0.0
    w = 2 * np.pi * 30.0
    amp = 1e-5
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(n_steps):
            s.setReal([vr["base_z"], vr["base_vz"], vr["base_az"]],
                      [amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)])
            s.doStep(t, h)
            t += h
        fmu_rates.append(n_part * n_sub * n_steps / (time.perf_counter() - t0))
    s.terminate()
    s.freeInstance()
    bed.prm[dk.P_DT] = h / n_sub
    bed.prime()
    shake(bed, 2, amp, 30.0, 10)  # compile / load the cache
    for r in range(repeats):
        _, _, _, wall = shake(bed, 2, amp, 30.0, n_steps * n_sub, t0_s=r * n_steps * h)
        bare_rates.append(n_part * n_sub * n_steps / wall)
    fm, bm = statistics.median(fmu_rates), statistics.median(bare_rates)
    return {"particles": n_part, "dem_substeps_per_step": n_sub,
            "fmu_particle_steps_per_s": stats(fmu_rates), "bare_particle_steps_per_s": stats(bare_rates),
            "ratio_fmu_over_bare": fm / bm}


def wall_per_simulated_second(fmu: Path, fill: float, repeats: int, duration_s: float = 0.1,
                              amp: float = 1e-4, f_hz: float = 30.0, h: float = 1e-4, axis: str = "z") -> dict:
    """Wall seconds per simulated second of the FMU at its default parameters but the fill,
    under a base sine of `amp` [m] at `f_hz` along `axis` (x, y or z) started at t = 0
    (communication step h [s]), over `duration_s` from initialisation, in a fresh instance per
    repeat."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    d = extract(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    w = 2 * np.pi * f_hz
    out = []
    for r in range(repeats):
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"w{r}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr["fill_fraction"]], [fill])
        s.exitInitializationMode()
        t = 0.0
        t0 = time.perf_counter()
        for _ in range(round(duration_s / h)):
            s.setReal([vr[f"base_{axis}"], vr[f"base_v{axis}"], vr[f"base_a{axis}"]],
                      [amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)])
            s.doStep(t, h)
            t += h
        out.append((time.perf_counter() - t0) / duration_s)
        s.terminate()
        s.freeInstance()
    return {"fill": fill, "axis": axis, "amplitude_m": amp, "frequency_hz": f_hz, "duration_s": duration_s,
            "wall_per_simulated_s": stats(out)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--fill", type=float, default=0.5)
    p.add_argument("--cells", type=int, default=None,
                   help="representative cells of the start-up and throughput runs (default the FMU's)")
    p.add_argument("--json", help="also write the figures to this JSON file")
    args = p.parse_args(argv)
    from fmu_src.builder import build
    from mgsp_core.config import default_design

    if args.cells is None:
        args.cells = default_design().particles.representative_cells

    with tempfile.TemporaryDirectory() as tmp:
        fmu = build(Path(tmp))
        res = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}
        startup(fmu, 0.0, args.cells, 1, cold=False)  # make sure the cache is warm
        res["startup_zero_fill_warm_s"] = startup(fmu, 0.0, args.cells, args.repeats, cold=False)
        res["startup_zero_fill_cold_s"] = startup(fmu, 0.0, args.cells, max(1, args.repeats // 2), cold=True)
        startup(fmu, args.fill, args.cells, 1, cold=False)
        res[f"startup_fill_{args.fill}_warm_s"] = startup(fmu, args.fill, args.cells, args.repeats, cold=False)
        res["step_overhead_zero_fill"] = step_overhead(fmu, args.repeats)
        res["particle_throughput"] = particle_throughput(fmu, args.fill, args.cells, args.repeats)
        res["wall_per_simulated_s_defaults"] = wall_per_simulated_second(fmu, args.fill, args.repeats)
        for axis in ("z", "x"):  # micro-vibration: 1e-5 m at 10 Hz, 4 mg at the base
            res[f"wall_per_simulated_s_micro_{axis}"] = wall_per_simulated_second(
                fmu, args.fill, args.repeats, duration_s=0.3, amp=1e-5, f_hz=10.0, axis=axis)
    text = json.dumps(res, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

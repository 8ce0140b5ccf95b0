"""Sweep results: the xarray Dataset, its NetCDF/CSV/UFF58 files and the summary table.

* :func:`assemble` -- the case results of :func:`harness.sweep.run_sweep` as one Dataset:
  dims ``(*grid, fill, input, output, frequency)``; ``H`` (complex transmissibility, payload
  CM displacement over base displacement, m/m, rad/rad, or mixed for translation-rotation
  pairs), ``coherence``, per-case ``dissipated_energy_j``, ``max_kinetic_energy_j``,
  ``wall_time_s``; the settings as JSON in ``attrs['settings']``.
* :func:`peak_amplification` -- the largest ``|H|`` in the sweep band and its frequency.
* :func:`summary_table` -- Markdown: peak amplification per fill for the paper's pairs,
  the change from 25 % to 93 % fill, beside the values the paper reports.
* :func:`write_netcdf` / :func:`read_netcdf` (scipy engine; ``H`` stored as real and
  imaginary parts), :func:`write_csv`, :func:`write_uff58` (pyuff, one file per fill; none
  for a one-point frequency axis, which pyuff cannot write).
* :func:`write_linear_frf_csv` -- the linear reference's transmissibility from one base axis
  (``mgsp linear-frf``).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from harness.presets import SweepSettings
from mgsp_core.interface import AXES

__all__ = ["PAPER_PAIRS", "PAPER_PEAKS", "UFF58_ONE_POINT_NOTE", "assemble", "peak_amplification",
           "read_netcdf", "summary_table", "write_all", "write_csv", "write_linear_frf_csv", "write_netcdf",
           "write_uff58"]

#: the paper's figures 3-14 as (input, output), in its order
PAPER_PAIRS = (("z", "z"), ("z", "y"), ("z", "x"), ("x", "x"), ("x", "y"), ("x", "z"),
               ("rx", "rx"), ("rx", "ry"), ("rx", "rz"), ("rz", "rx"), ("rz", "ry"), ("rz", "rz"))
#: figure number of each pair in the paper
PAPER_FIGURE = {p: 3 + i for i, p in enumerate(PAPER_PAIRS)}
#: peak amplifications the paper's text reports, (input, output) -> (low-fill value, 93 % value);
#: the low-fill value is at 25 % fill except thetaZ/thetaZ (298.5 is without particles)
PAPER_PEAKS = {
    ("z", "z"): (25.0, 8.0), ("z", "x"): (98.0, 75.0), ("z", "y"): (10.0, 5.0),
    ("x", "x"): (164.0, 130.0), ("x", "y"): (14.0, 8.8), ("x", "z"): (9.9, 7.5),
    ("rx", "rx"): (287.0, 150.0), ("rx", "ry"): (73.0, 42.0), ("rx", "rz"): (40.6, 32.0),
    ("rz", "rx"): (201.0, 109.0), ("rz", "ry"): (251.0, 140.0), ("rz", "rz"): (298.5, 268.5),
}
LABEL = {"x": "X", "y": "Y", "z": "Z", "rx": "θX", "ry": "θY", "rz": "θZ"}
#: why a sweep of one frequency has no UFF58 files (:func:`write_uff58`)
UFF58_ONE_POINT_NOTE = ("UFF58: not written, the frequency axis has one point (pyuff cannot write a "
                        "one-point abscissa); the NetCDF and CSV files hold the result.")


def assemble(results: dict, settings: SweepSettings):
    """One Dataset from ``{Case: result}`` (every case of the settings' grid).

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    grid_names = list(settings.grid)
    first = next(iter(results.values()))
    freq = np.asarray(first["frequency"])
    shape_case = [len(settings.grid[g]) for g in grid_names] + [len(settings.fills), len(settings.inputs)]
    H = np.full(shape_case + [len(AXES), freq.size], np.nan + 0j)
    coh = np.full(H.shape, np.nan)
    per_case = {k: np.full(shape_case, np.nan) for k in
                ("dissipated_energy_j", "max_kinetic_energy_j", "wall_time_s", "simulated_s")}
    stepped = "step_settled" in first
    per_step = {k: np.full(shape_case + [freq.size], np.nan) for k in
                (("step_uncertainty", "step_drift", "step_settled", "step_dwell_s") if stepped else ())}
    exact = np.zeros(shape_case, dtype=bool)
    for case, r in results.items():
        if not np.array_equal(np.asarray(r["frequency"]), freq):
            raise ValueError(f"case {case.name()} has another frequency grid")
        idx = tuple(settings.grid[g].index(v) for g, v in case.grid) + (
            settings.fills.index(case.fill), settings.inputs.index(case.input))
        H[idx] = r["H"]
        coh[idx] = r["coherence"]
        for k in per_case:
            per_case[k][idx] = r[k]
        for k in per_step:
            per_step[k][idx] = r[k]
        exact[idx] = r.get("exact", False)
    dims_case = grid_names + ["fill", "input"]
    dims = dims_case + ["output", "frequency"]
    coords = {g: list(settings.grid[g]) for g in grid_names}
    coords.update(fill=list(settings.fills), input=list(settings.inputs), output=list(AXES),
                  frequency=freq)
    ds = xr.Dataset(
        {"H": (dims, H, {"long_name": "transmissibility, payload CM displacement / base displacement",
                         "units": "m/m, rad/rad (m/rad or rad/m across kinds)"}),
         "coherence": (dims, coh, {"long_name": "ordinary coherence", "units": "1"}),
         **{k: (dims_case, v, {"units": "J" if k.endswith("_j") else "s"}) for k, v in per_case.items()},
         "exact": (dims_case, exact, {"long_name": "computed exactly from the linear model (no particles, "
                                                   "steady state: python-control), not simulated"})},
        coords=coords)
    if stepped:
        dims_step = dims_case + ["frequency"]
        ds["step_uncertainty"] = (dims_step, per_step["step_uncertainty"], {
            "long_name": "relative standard error of the step's estimate (the input's three "
                         "payload axes)", "units": "1"})
        ds["step_drift"] = (dims_step, per_step["step_drift"], {
            "long_name": "relative difference of the means of the estimate's two halves", "units": "1"})
        ds["step_settled"] = (dims_step, per_step["step_settled"].astype(bool), {
            "long_name": "step settled within the settle tolerance before the longest dwell"})
        ds["step_dwell_s"] = (dims_step, per_step["step_dwell_s"], {
            "long_name": "time spent at the step frequency", "units": "s"})
    ds["frequency"].attrs["units"] = "Hz"
    ds["fill"].attrs.update(units="1", long_name="fill fraction")
    ds.attrs.update(
        title="MGSP particle-damped isolator: base-to-payload transmissibility",
        estimator=settings.estimator_label() + (
            f", nperseg {int(first['nperseg'])}, nfft {int(first['nfft'])}" if settings.excitation == "swept" else ""),
        excitation=settings.excitation_label(),
        rotational_input="pure rotation of the base about its centre, the other five base DOFs "
                         "held at 0 (the paper left the base's Z translation free for thetaX)",
        settings=json.dumps(settings.to_dict(), sort_keys=True))
    return ds


def peak_amplification(ds):
    """Largest ``|H|`` over the sweep band (bins with coherence not required).

    Returns
    -------
    peak : xarray.DataArray, dims ``(*grid, fill, input, output)``
    frequency : xarray.DataArray, same dims [Hz]
    """
    mag = np.abs(ds["H"])
    return mag.max("frequency"), mag.idxmax("frequency")


def peak_settled(ds):
    """Whether the step at each peak settled (a stepped sine; True for a swept sine).

    Returns
    -------
    xarray.DataArray of bool, dims ``(*grid, fill, input, output)``
    """
    import xarray as xr

    _, f_peak = peak_amplification(ds)
    if "step_settled" not in ds:
        return xr.full_like(f_peak, True, dtype=bool)
    return ds["step_settled"].sel(frequency=f_peak).astype(bool).drop_vars("frequency")


def _fmt(v):
    if v is None or not np.isfinite(v):
        return "n/a"
    return f"{v:.3g}" if v < 100 else f"{v:.0f}"


def summary_table(ds, grid_point: dict | None = None) -> str:
    """Markdown table of peak amplifications beside the paper's values.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`assemble`.
    grid_point : dict, optional
        Selection of the extra grid dimensions (default: their first values).
    """
    peak, f_peak = peak_amplification(ds)
    sel = {g: (grid_point or {}).get(g, ds[g].values[0]) for g in peak.dims
           if g not in ("fill", "input", "output")}
    peak, f_peak, settled = peak.sel(sel), f_peak.sel(sel), peak_settled(ds).sel(sel)
    fills = [float(f) for f in ds["fill"].values]
    head = ["pair (fig.)"] + [f"{100 * f:g} %" for f in fills] + [
        "ours 25→93 %", "paper 25 %", "paper 93 %", "paper 25→93 %"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    inputs = set(ds["input"].values)
    unsettled = False
    for i, o in PAPER_PAIRS:
        if i not in inputs:
            continue
        vals = [float(peak.sel(input=i, output=o, fill=f)) for f in fills]
        fr = [float(f_peak.sel(input=i, output=o, fill=f)) for f in fills]
        ok = [bool(settled.sel(input=i, output=o, fill=f)) for f in fills]
        cells = [f"{_fmt(v)} @ {x:.0f} Hz" + ("" if good or f == 0.0 else "‡")
                 for v, x, good, f in zip(vals, fr, ok, fills)]
        unsettled |= not all(good for good, f in zip(ok, fills) if f > 0.0)
        ours = "n/a"
        if 0.25 in fills and 0.93 in fills:
            a, b = vals[fills.index(0.25)], vals[fills.index(0.93)]
            ours = f"{100 * (b / a - 1):+.0f} %"
        p25, p93 = PAPER_PEAKS[(i, o)]
        note = "*" if (i, o) == ("rz", "rz") else ""
        rows.append(f"| {LABEL[o]}/{LABEL[i]} ({PAPER_FIGURE[(i, o)]}) | " + " | ".join(cells)
                    + f" | {ours} | {_fmt(p25)}{note} | {_fmt(p93)} | {100 * (p93 / p25 - 1):+.0f} %{note} |")
    rows.append("")
    rows.append("Peak |H| = largest transmissibility magnitude in the sweep band (m/m or rad/rad), "
                "with its frequency. * the paper's 298.5 for θZ/θZ is without particles, not at 25 %.")
    if unsettled:
        rows.append("‡ the step of this peak did not settle within the longest dwell: the value is "
                    "the last estimate, not a steady state (`step_drift` says how far it still moved).")
    if "step_settled" in ds:
        steps = ds["step_settled"].sel(sel)
        for f in fills:
            s = steps.sel(fill=f)
            if not bool(s.all()):
                rows.append(f"At {100 * f:g} % fill {int((~s).sum())} of {s.size} steps (inputs x steps) did "
                            f"not settle within the longest dwell; `step_settled`, `step_uncertainty` and "
                            f"`step_drift` in transmissibility.nc say which and by how much.")
    if 0.0 in fills and "exact" in ds and bool(ds["exact"].sel(sel).sel(fill=0.0).all()):
        rows.append("The 0 % column is exact, not simulated: without particles the steady state is "
                    "the linear model's (python-control, as `mgsp linear-frf`), here at the step "
                    "frequencies; between them its peak reaches about 1/(2 zeta) = 300.")
    return "\n".join(rows)


# ---------------------------------------------------------------- files

def write_netcdf(ds, path) -> Path:
    """NetCDF (scipy engine, NETCDF3 64-bit offset); complex ``H`` as ``H_real``, ``H_imag``."""
    path = Path(path)
    out = ds.copy()
    out["H_real"] = out["H"].real.assign_attrs(out["H"].attrs)
    out["H_imag"] = out["H"].imag.assign_attrs(out["H"].attrs)
    out = out.drop_vars("H")
    tmp = path.with_name(path.name + ".tmp")
    out.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")
    tmp.replace(path)
    return path


def read_netcdf(path):
    """A Dataset written by :func:`write_netcdf`, with complex ``H`` restored."""
    import xarray as xr

    with xr.open_dataset(path, engine="scipy") as f:
        ds = f.load()
    ds["H"] = (ds["H_real"] + 1j * ds["H_imag"]).assign_attrs(ds["H_real"].attrs)
    ds = ds.drop_vars(["H_real", "H_imag"])
    for name in ("input", "output"):
        ds[name] = ds[name].astype(str)
    return ds


def write_csv(ds, path) -> Path:
    """Long-format CSV: grid values, fill, input, output, frequency_hz, magnitude, phase_deg, coherence."""
    path = Path(path)
    grid = [d for d in ds["H"].dims if d not in ("fill", "input", "output", "frequency")]
    H = ds["H"].transpose(*grid, "fill", "input", "output", "frequency")
    coh = ds["coherence"].transpose(*H.dims)
    f = ds["frequency"].values
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(grid + ["fill", "input", "output", "frequency_hz", "magnitude", "phase_deg", "coherence"])
        for idx in np.ndindex(*H.shape[:-1]):
            labels = [H[d].values[k] for d, k in zip(H.dims[:-1], idx)]
            h = H.values[idx]
            c = coh.values[idx]
            for k in range(f.size):
                w.writerow([str(x) for x in labels] + [f"{f[k]:.6g}", f"{abs(h[k]):.8g}",
                                                       f"{np.degrees(np.angle(h[k])):.5f}", f"{c[k]:.6f}"])
    return path


def write_linear_frf_csv(f_hz, h, input_axis: str, path) -> Path:
    """CSV of a linear transmissibility: ``freq_hz``, then ``<output>_mag`` and
    ``<output>_phase_deg`` for the six payload CM outputs; f_hz (n_f,) [Hz], h (6, n_f) complex."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["freq_hz"] + [f"{ax}_{c}" for ax in AXES for c in ("mag", "phase_deg")])
        for k in range(len(f_hz)):
            row = [f"{f_hz[k]:.9g}"]
            for i in range(6):
                row += [f"{abs(h[i, k]):.9g}", f"{np.degrees(np.angle(h[i, k])):.6f}"]
            w.writerow(row)
    return path


def write_uff58(ds, out_dir) -> list[Path]:
    """UFF58 transmissibility files (pyuff), one per fill fraction (and grid point).

    Reference node 1 = base centre, response node 2 = payload CM; directions 1-6 =
    +X, +Y, +Z, +RX, +RY, +RZ; function type 4 (FRF; pyuff does not write type 5,
    transmissibility, so ID line 1 says what it is), complex double. An evenly spaced
    frequency axis (a swept sine's bins) is written as start and increment, an uneven one (a
    stepped sine's steps) point by point (6 significant digits). pyuff cannot write a
    one-point abscissa (it takes the increment from the first two points): with one
    frequency no file is written (:data:`UFF58_ONE_POINT_NOTE`).

    Returns
    -------
    list of Path
        The files written (empty with one frequency).
    """
    import pyuff

    f = ds["frequency"].values
    if f.size < 2:
        return []
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    even = bool(np.allclose(np.diff(f), f[1] - f[0], rtol=1e-9, atol=0.0))
    grid = [d for d in ds["H"].dims if d not in ("fill", "input", "output", "frequency")]
    paths = []
    points = [dict(zip(grid, combo)) for combo in np.ndindex(*[ds.sizes[g] for g in grid])] or [{}]
    for point in points:
        sub = ds.isel(point) if point else ds
        tag = "".join(f"_{g}{ds[g].values[k]}" for g, k in point.items())
        for fill in sub["fill"].values:
            path = out_dir / f"transmissibility_fill{100 * float(fill):02.0f}{tag}.uff"
            if path.exists():
                path.unlink()
            sets = []
            for i in sub["input"].values:
                for o in sub["output"].values:
                    h = sub["H"].sel(fill=fill, input=i, output=o).values
                    sets.append(pyuff.prepare_58(
                        binary=0, func_type=4, rsp_node=2, rsp_dir=AXES.index(o) + 1, ref_node=1,
                        ref_dir=AXES.index(i) + 1, data=h.astype(complex), x=f,
                        id1=f"MGSP transmissibility {o}/{i}", id2=f"fill fraction {float(fill):g}",
                        id3=ds.attrs.get("estimator", "")[:80], id4=ds.attrs.get("excitation", "")[:80],
                        id5="payload CM / base centre", abscissa_spacing=int(even), abscissa_spec_data_type=18,
                        ordinate_spec_data_type=8, orddenom_spec_data_type=8, ord_data_type=6,
                        num_pts=f.size, abscissa_min=float(f[0]),
                        abscissa_inc=float(f[1] - f[0]),
                        abscissa_axis_units_lab="Hz", ordinate_axis_units_lab="-"))
            uff = pyuff.UFF(str(path))
            uff.write_sets(sets, mode="overwrite")
            paths.append(path)
    return paths


def write_all(ds, out_dir) -> dict:
    """NetCDF, CSV, UFF58 and the Markdown table into out_dir; returns their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"netcdf": write_netcdf(ds, out_dir / "transmissibility.nc"),
             "csv": write_csv(ds, out_dir / "transmissibility.csv"),
             "uff58": write_uff58(ds, out_dir / "uff58")}
    table = out_dir / "summary.md"
    settings = json.loads(ds.attrs["settings"])
    wall = ds["wall_time_s"]
    text = [f"# Peak amplification: ours ({settings['preset']} preset) beside the paper's", "",
            summary_table(ds), "", f"- Excitation: {ds.attrs['excitation']}.",
            f"- Estimator: {ds.attrs['estimator']}.", f"- Rotational input: {ds.attrs['rotational_input']}.",
            f"- FMU parameters: {json.dumps(settings['parameters'])}"
            + (f"; grid {json.dumps(settings['grid'])}" if settings['grid'] else "") + ".",
            f"- Case wall time: total {float(wall.sum()):.0f} s, longest {float(wall.max()):.0f} s "
            f"(per-case times in transmissibility.nc, variable wall_time_s)."]
    if not paths["uff58"]:
        text.append(f"- {UFF58_ONE_POINT_NOTE}")
    table.write_text("\n".join(text) + "\n")
    paths["table"] = table
    return paths


#: columns of the system CSV: name, (record, row) of :class:`harness.system.SystemRun`
_SYSTEM_COLUMNS = (
    ("drive_fz_n", "drive", 2), ("table_z_m", "table", 2), ("table_az_m_s2", "table", 14),
    ("table_ry_rad", "table", 4), ("table_ary_rad_s2", "table", 16), ("payload_z_m", "payload", 2),
    ("payload_az_m_s2", "payload", 14), ("payload_ry_rad", "payload", 4),
    ("payload_ary_rad_s2", "payload", 16), ("reaction_fz_n", "reaction", 2),
    ("reaction_my_nm", "reaction", 4),
)


def write_system_csv(run, path, every: int = 10) -> Path:
    """A system run (:class:`harness.system.SystemRun`) as CSV, every `every`-th communication
    point: time, drive force, the table's and the payload's vertical and pitch motion, the
    reaction, the interface power and work and the particles' dissipated energy (SI units,
    named in the header)."""
    k = slice(None, None, every)
    cols = {"time_s": run.time[k]}
    cols.update({name: getattr(run, rec)[row][k] for name, rec, row in _SYSTEM_COLUMNS})
    cols["interface_power_w"] = run.interface_power[k]
    cols["interface_work_j"] = run.interface_work[k]
    cols["particle_dissipated_energy_j"] = run.particle_dissipated_energy[k]
    path = Path(path)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(zip(*(np.asarray(v).tolist() for v in cols.values())))
    return path

"""Results: Dataset assembly, NetCDF/CSV/UFF58 round trips, the summary table and figures,
on synthetic single-mode transmissibilities (no FMU)."""

import csv

import numpy as np
import pytest

from harness.figures import figure_data, paper_figures, plot_pair
from harness.presets import SweepSettings
from harness.results import (
    LABEL,
    PAPER_FIGURE,
    PAPER_PAIRS,
    PAPER_PEAKS,
    UFF58_ONE_POINT_NOTE,
    assemble,
    packings_table,
    peak_amplification,
    read_netcdf,
    summary_table,
    write_all,
)
from harness.sweep import cases
from mgsp_core.interface import AXES

F = np.linspace(5.0, 300.0, 600)


def sdof(zeta, fn=30.43):
    """Base-excitation transmissibility of one mode, (1 + 2 i zeta r) / (1 - r^2 + 2 i zeta r)."""
    r = F / fn
    return (1 + 2j * zeta * r) / (1 - r**2 + 2j * zeta * r)


@pytest.fixture(scope="module")
def settings():
    return SweepSettings(preset="synthetic", grid={"seed": (0, 1)}).validated()


@pytest.fixture(scope="module")
def ds(settings):
    results = {}
    for c in cases(settings):
        zeta = 0.002 + 0.05 * c.fill + 0.001 * dict(c.grid)["seed"]
        H = np.array([sdof(zeta) * (k + 1) / 6 for k in range(6)])
        results[c] = {"frequency": F, "H": H, "coherence": np.full(H.shape, 0.999),
                      "dissipated_energy_j": c.fill, "max_kinetic_energy_j": 0.0, "wall_time_s": 1.0,
                      "simulated_s": 5.0, "nperseg": 1000, "nfft": 1024, "host": 1}
    return assemble(results, settings)


def test_dataset_dims_and_peaks(ds, settings):
    assert ds["H"].dims == ("seed", "fill", "input", "output", "frequency")
    assert ds.sizes["fill"] == 5 and ds.sizes["input"] == 4 and ds.sizes["output"] == 6
    peak, f_peak = peak_amplification(ds)
    zeta = 0.002 + 0.05 * 0.25
    expected = np.abs(sdof(zeta)).max()  # the z output carries weight 3/6
    assert float(peak.sel(seed=0, fill=0.25, input="x", output="z")) == pytest.approx(0.5 * expected, rel=1e-12)
    assert abs(float(f_peak.sel(seed=0, fill=0.0, input="z", output="z")) - 30.43) < F[1] - F[0]
    assert "pure rotation" in ds.attrs["rotational_input"]


def test_netcdf_round_trip(ds, tmp_path):
    paths = write_all(ds, tmp_path)
    back = read_netcdf(paths["netcdf"])
    np.testing.assert_array_equal(back["H"].values, ds["H"].values)
    np.testing.assert_array_equal(back["coherence"].values, ds["coherence"].values)
    assert list(back["input"].values) == list(ds["input"].values)
    assert back.attrs["settings"] == ds.attrs["settings"]


def test_csv_and_uff58(ds, tmp_path):
    import pyuff

    paths = write_all(ds, tmp_path)
    with open(paths["csv"]) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 5 * 4 * 6 * F.size
    r = next(r for r in rows if r["seed"] == "1" and r["fill"] == "0.5" and r["input"] == "rz"
             and r["output"] == "rz" and abs(float(r["frequency_hz"]) - F[100]) < 1e-3)
    h = ds["H"].sel(seed=1, fill=0.5, input="rz", output="rz").values[100]
    assert float(r["magnitude"]) == pytest.approx(abs(h), rel=1e-7)
    assert float(r["phase_deg"]) == pytest.approx(np.degrees(np.angle(h)), abs=1e-4)
    uffs = paths["uff58"]
    assert len(uffs) == 2 * 5
    sets = pyuff.UFF(str(uffs[0])).read_sets()
    assert len(sets) == 4 * 6
    s = next(s for s in sets if s["ref_dir"] == 3 and s["rsp_dir"] == 3)  # z over z
    fill0 = float(ds["fill"].values[0])
    np.testing.assert_allclose(s["data"], ds["H"].sel(seed=0, fill=fill0, input="z", output="z").values,
                               rtol=1e-9)
    np.testing.assert_allclose(s["x"], F, rtol=1e-5)  # UFF58 writes the abscissa increment in 6 digits
    assert UFF58_ONE_POINT_NOTE not in paths["table"].read_text()


def test_uff58_keeps_uneven_step_frequencies(tmp_path):
    """A stepped sine's steps are unevenly spaced: each frequency is written, not start + k step."""
    import pyuff
    import xarray as xr

    from harness.results import write_uff58

    f = np.array([5.0, 10.0, 25.0, 25.5, 300.0])
    h = (np.arange(f.size) + 1.0) * (1 + 0.5j)
    H = np.broadcast_to(h, (1, 1, 6, f.size)).astype(complex)
    ds = xr.Dataset({"H": (("fill", "input", "output", "frequency"), H)},
                    coords={"fill": [0.25], "input": ["z"], "output": list(AXES), "frequency": f})
    (path,) = write_uff58(ds, tmp_path)
    s = pyuff.UFF(str(path)).read_sets(0)
    np.testing.assert_allclose(s["x"], f, rtol=1e-6)
    np.testing.assert_allclose(s["data"], h, rtol=1e-9)


def test_one_frequency_writes_everything_but_uff58(tmp_path):
    """A stepped sweep of one frequency: pyuff cannot write a one-point abscissa, so no UFF58
    file is written and summary.md says why; the NetCDF, CSV, table and figures are written."""
    s = SweepSettings(preset="one", fills=(0.0, 0.25), inputs=("rz",), excitation="stepped",
                      frequencies_hz=(28.0,)).validated()
    one = np.ones(1)
    results = {c: {"frequency": np.array([28.0]), "H": np.full((6, 1), 2.0 + c.fill * 1j),
                   "coherence": np.full((6, 1), np.nan), "dissipated_energy_j": c.fill,
                   "max_kinetic_energy_j": 0.0, "wall_time_s": 1.0, "simulated_s": 5.0, "nperseg": 0,
                   "nfft": 0, "host": 1, "step_uncertainty": 0.01 * one, "step_drift": 0.01 * one,
                   "step_settled": one.astype(bool), "step_dwell_s": one, "step_communication_step_s": one, "step_lines_hz": np.full((2, one.size), np.nan)}
               for c in cases(s)}
    ds = assemble(results, s)
    paths = write_all(ds, tmp_path)
    assert paths["uff58"] == [] and not (tmp_path / "uff58").exists()
    assert UFF58_ONE_POINT_NOTE in paths["table"].read_text()
    np.testing.assert_array_equal(read_netcdf(paths["netcdf"])["H"].values, ds["H"].values)
    with open(paths["csv"]) as fh:
        assert len(list(csv.DictReader(fh))) == 2 * 6
    assert "| θZ/θZ (14) | 2 @ 28 Hz | 2.02 @ 28 Hz |" in summary_table(ds)
    assert [p.name for p in paper_figures(ds, tmp_path / "figures")] == [
        "fig12_rx_over_rz.png", "fig13_ry_over_rz.png", "fig14_rz_over_rz.png"]


def shown(text):
    """A number of the table (a trailing ' %', '*' or '‡' dropped)."""
    return float(text.rstrip("*‡").removesuffix(" %"))


def cells(line):
    """The cells of a Markdown table row."""
    return [c.strip() for c in line.strip("|").split("|")]


#: the table's rounding (3 significant digits, whole numbers from 100) is within 0.5 %
DISPLAYED = 5.01e-3


@pytest.mark.parametrize("grid_point", [None, {"seed": 1}])
def test_summary_table_beside_paper(ds, grid_point):
    """Each row is the Dataset's peak |H| and its frequency per fill at the grid point asked
    for (default the first), our change from 25 % to 93 % fill, and the paper's values and
    change from PAPER_PEAKS."""
    text = summary_table(ds, grid_point)
    header, _, *rows = [cells(line) for line in text.splitlines() if line.startswith("|")]
    fills = [float(f) for f in ds["fill"].values]
    assert header == ["pair (fig.)", *[f"{100 * f:g} %" for f in fills], "ours 25→93 %",
                      "paper 25 %", "paper 93 %", "paper 25→93 %"]
    pairs = [(i, o) for i, o in PAPER_PAIRS if i in ds["input"].values]
    assert len(rows) == len(pairs) == len(PAPER_PAIRS)
    mag = np.abs(ds["H"].sel(seed=(grid_point or {}).get("seed", 0)))
    for (i, o), row in zip(pairs, rows):
        name, *ours, change, paper_25, paper_93, paper_change = row
        assert name == f"{LABEL[o]}/{LABEL[i]} ({PAPER_FIGURE[(i, o)]})"
        peaks = {}
        for f, cell in zip(fills, ours):
            h = mag.sel(fill=f, input=i, output=o).values
            value, frequency = cell.split(" @ ")
            peaks[f] = h.max()
            assert shown(value) == pytest.approx(h.max(), rel=DISPLAYED), f"{o}/{i} peak at {f:g} fill"
            assert shown(frequency.removesuffix(" Hz")) == pytest.approx(F[h.argmax()], abs=0.5)
        assert shown(change) == pytest.approx(100 * (peaks[0.93] / peaks[0.25] - 1), abs=0.5)
        p25, p93 = PAPER_PEAKS[(i, o)]
        assert shown(paper_25) == pytest.approx(p25, rel=DISPLAYED)
        assert shown(paper_93) == pytest.approx(p93, rel=DISPLAYED)
        assert shown(paper_change) == pytest.approx(100 * (p93 / p25 - 1), abs=0.5)
        assert paper_25.endswith("*") == ((i, o) == ("rz", "rz")), "θZ/θZ's paper value is without particles"
    assert "The 0 % column is exact" not in text, "a simulated zero-fill column is not called exact"
    exact = ds.copy()
    exact["exact"] = ds["exact"] | (ds["fill"] == 0.0)
    assert "The 0 % column is exact" in summary_table(exact, grid_point)


def test_summary_table_marks_cases_past_the_envelope_and_the_overlap_bound(ds):
    """A case beyond the envelope carries §, one whose contacts overlapped past the bound (5 %
    of the radius) carries ¶, each with its note; an unmarked dataset has neither."""
    from mgsp_core.config import OVERLAP_BOUND

    marked = ds.copy()
    marked["within_envelope"] = marked["within_envelope"].copy()
    marked["within_envelope"].loc[{"seed": 0, "fill": 0.5, "input": "x"}] = False
    marked["max_overlap_ratio"] = marked["max_overlap_ratio"].fillna(0.0)
    marked["max_overlap_ratio"].loc[{"seed": 0, "fill": 0.93, "input": "x"}] = 2 * OVERLAP_BOUND
    text = summary_table(marked)
    xx = next(line for line in text.splitlines() if line.startswith("| X/X (6)")).split("|")
    assert xx[4].strip().endswith("§") and xx[6].strip().endswith("¶") and "§" not in xx[3]
    assert "beyond the operating envelope" in text and "where the softened Hertz contact is trusted" in text
    plain = summary_table(ds)
    assert "§" not in plain and "¶" not in plain


def test_summary_table_marks_unsettled_peaks(ds):
    """A stepped sine's peak whose step did not settle carries a mark and a note."""
    import xarray as xr

    stepped = ds.copy()
    settled = xr.ones_like(ds["H"].isel(output=0), dtype=bool).drop_vars("output")
    _, f_peak = peak_amplification(ds)
    f_zz = float(f_peak.sel(seed=0, fill=0.25, input="z", output="z"))
    settled.loc[dict(seed=0, fill=0.25, input="z", frequency=f_zz)] = False
    stepped["step_settled"] = settled
    text = summary_table(stepped)
    zz = next(line for line in text.splitlines() if line.startswith("| Z/Z (3)"))
    assert zz.count("‡") == 1 and "Hz‡" in zz.split("|")[3], "the 25 % Z/Z cell is marked"
    assert "did not settle within the longest dwell" in text
    assert "‡" not in summary_table(ds), "nothing is marked without unsettled steps"


def test_packings_table_spreads_the_peaks_over_the_seeds(ds, tmp_path):
    """With a seed dimension: per direct pair and fill with particles, the median, range and
    spread of the peaks over the packings, computed from H; a spread of 5 % or more is marked
    and explained (here the damping ratio differs by 0.001 between the two seeds: 6.7 % at
    25 % fill, 2 % at 93 %); zero fill (no particles) has no row; write_all puts the table in
    summary.md."""
    text = packings_table(ds)
    rows = [cells(line) for line in text.splitlines() if line.startswith("|")][2:]
    fills = [float(f) for f in ds["fill"].values if f > 0]
    assert [(r[0], r[1]) for r in rows] == [(f"{LABEL[i]}/{LABEL[i]}", f"{100 * f:g} %")
                                            for i in ds["input"].values for f in fills]
    mag = np.abs(ds["H"])
    marks = {}
    for name, fill, median, span, spread, where in rows:
        i = next(a for a in ds["input"].values if LABEL[a] == name.split("/")[0])
        p = mag.sel(input=i, output=i, fill=float(fill.removesuffix(" %")) / 100).max("frequency").values
        lo, hi = span.split("-")
        assert shown(median) == pytest.approx(np.median(p), rel=DISPLAYED)
        assert (shown(lo), shown(hi)) == pytest.approx((p.min(), p.max()), rel=DISPLAYED)
        value = (p.max() - p.min()) / np.median(p)
        assert shown(spread.removesuffix(" **>**")) == pytest.approx(100 * value, abs=0.05)
        assert spread.endswith("**>**") == (value >= 0.05)
        assert where.endswith(" Hz") and abs(float(where.removesuffix(" Hz").split("-")[0]) - 30.43) < F[1] - F[0]
        marks[fill] = spread.endswith("**>**")
    assert marks["25 %"] and not marks["93 %"], "the bound separates the two fills' spreads"
    assert "one packing's peak is one sample" in text
    write_all(ds, tmp_path)
    assert "## Peaks over the packings of the particles" in (tmp_path / "summary.md").read_text()


def test_figures_compute_then_plot(ds, tmp_path):
    d = figure_data(ds, "rx", "ry")
    assert d.figure == 10 and set(d.magnitude) == {0.0, 0.25, 0.5, 0.75, 0.93}
    assert d.magnitude[0.5].shape == F.shape
    assert d.settled == {}, "a swept sine has no steps"
    paths = paper_figures(ds, tmp_path)
    assert len(paths) == 12 and all(p.stat().st_size > 10_000 for p in paths)
    assert paths[0].name == "fig03_z_over_z.png"
    stepped = ds.copy()
    settled = np.ones(ds["H"].isel(output=0).shape, dtype=bool)
    settled[0, 1, 1, 7] = False  # seed 0, 25 % fill, input z, one frequency
    stepped["step_settled"] = (("seed", "fill", "input", "frequency"), settled)
    d = figure_data(stepped, "z", "z")
    assert np.flatnonzero(~d.settled[0.25]).tolist() == [7] and d.settled[0.93].all()
    assert plot_pair(d, tmp_path / "stepped.png").stat().st_size > 10_000


def test_cases_with_their_own_steps(tmp_path):
    """Refined peaks give each case its own steps: the frequency axis is their union, H is nan
    where a case has no step, step_measured says where it has; the CSV and UFF58 hold each
    case's own steps only, the peak and the unsettled count read only measured steps."""
    import pyuff

    s = SweepSettings(preset="own", fills=(0.25, 0.5), inputs=("z",), excitation="stepped",
                      frequencies_hz=(5.0, 30.0, 300.0), peak_resolution_hz=0.1).validated()
    steps = {0.25: np.array([5.0, 29.9, 30.0, 30.1, 300.0]), 0.5: np.array([5.0, 28.0, 30.0, 300.0])}
    results = {}
    for c in cases(s):
        f = steps[c.fill]
        n = f.size
        h = np.abs(sdof(0.05 * c.fill, 29.95)[np.searchsorted(F, f)]) + 0j
        results[c] = {"frequency": f, "H": np.broadcast_to(h, (6, n)).copy(),
                      "coherence": np.full((6, n), np.nan), "dissipated_energy_j": 0.0,
                      "max_kinetic_energy_j": 0.0, "wall_time_s": 1.0, "simulated_s": 5.0, "nperseg": 0,
                      "nfft": 0, "host": 1, "step_uncertainty": np.full(n, 0.01),
                      "step_drift": np.full(n, 0.01),
                      "step_settled": f != 28.0, "step_dwell_s": np.ones(n), "step_communication_step_s": np.ones(n), "step_lines_hz": np.full((2, n), np.nan)}
    ds = assemble(results, s)
    np.testing.assert_array_equal(ds["frequency"].values, [5.0, 28.0, 29.9, 30.0, 30.1, 300.0])
    z = ds["H"].sel(input="z", output="z")
    assert np.isnan(z.sel(fill=0.25, frequency=28.0)) and np.isnan(z.sel(fill=0.5, frequency=29.9))
    assert ds["step_measured"].sel(input="z").sum("frequency").values.tolist() == [5, 4]
    _, f_peak = peak_amplification(ds)
    assert float(f_peak.sel(fill=0.5, input="z", output="z")) == 30.0
    assert "At 50 % fill 1 of 4 steps" in summary_table(ds)
    assert "At 25 % fill" not in summary_table(ds)
    paths = write_all(ds, tmp_path)
    with open(paths["csv"]) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 * (5 + 4)
    for fill, path in zip((0.25, 0.5), sorted(paths["uff58"])):
        sets = pyuff.UFF(str(path)).read_sets()
        np.testing.assert_allclose(sets[2]["x"], steps[fill], rtol=1e-6)
    np.testing.assert_array_equal(read_netcdf(paths["netcdf"])["step_measured"].values,
                                  ds["step_measured"].values)
    for p in paper_figures(ds, tmp_path / "figures"):
        assert p.stat().st_size > 0


def test_modal_parameters_of_the_direct_peaks(tmp_path):
    """LSCF on evenly spaced FRFs (bins 0.05 Hz apart): a single mode (zeta 0.02) and two
    (zeta 0.05 at 30.43 Hz, the larger peak, and 0.01 at 45 Hz, about a third as high, as a
    locked bed splits the suspension peak): each natural frequency within 0.1 % and damping
    within 3 %, the largest peak as mode 1, nan for a second mode that is not there; in the
    Dataset and in the summary's table; a stepped sine's Dataset is left alone, on an uneven
    axis and on an even one."""
    import xarray as xr

    from harness.results import with_modal_parameters

    s = SweepSettings(preset="lscf", fills=(0.25, 0.5), inputs=("z",)).validated()
    f = np.linspace(10.0, 60.0, 1001)

    def mode(fn, zeta, gain=1.0):
        r = f / fn
        return gain * (1 + 2j * zeta * r) / (1 - r**2 + 2j * zeta * r)

    results = {}
    for c in cases(s):
        h = mode(30.43, 0.02) if c.fill == 0.25 else mode(30.43, 0.05) + mode(45.0, 0.01, 0.1)
        H = np.array([h * (k == 2) for k in range(6)])
        results[c] = {"frequency": f, "H": H, "coherence": np.ones(H.shape), "dissipated_energy_j": 0.0,
                      "max_kinetic_energy_j": 0.0, "wall_time_s": 1.0, "simulated_s": 5.0, "nperseg": 1000,
                      "nfft": 1024, "host": 1}
    ds = with_modal_parameters(assemble(results, s))
    fn, zeta = ds["modal_frequency_hz"].sel(input="z"), ds["modal_damping_ratio"].sel(input="z")
    assert float(fn.sel(fill=0.25, mode=1)) == pytest.approx(30.43, rel=1e-3)
    assert float(zeta.sel(fill=0.25, mode=1)) == pytest.approx(0.02, rel=0.03)
    assert np.isnan(float(fn.sel(fill=0.25, mode=2))) and np.isnan(float(zeta.sel(fill=0.25, mode=2)))
    for m, (fm, zm) in enumerate(((30.43, 0.05), (45.0, 0.01)), start=1):
        assert float(fn.sel(fill=0.5, mode=m)) == pytest.approx(fm, rel=1e-3)
        assert float(zeta.sel(fill=0.5, mode=m)) == pytest.approx(zm, rel=0.03)
    assert "## Modal parameters of the direct peaks (LSCF)" in write_all(ds, tmp_path)["table"].read_text()
    bare = ds.drop_vars(["modal_frequency_hz", "modal_damping_ratio"])
    uneven = bare.isel(frequency=[0, 3, 10, 50, 100, 200, 300, 400, 500])
    assert "modal_damping_ratio" not in with_modal_parameters(uneven)
    stepped = bare.assign(step_settled=xr.ones_like(bare["frequency"], dtype=bool))
    assert "modal_damping_ratio" not in with_modal_parameters(stepped), "evenly spaced steps are no band"


def test_summary_names_the_cells_each_input_simulated(settings, tmp_path):
    """The cells a case simulated are a per-case variable and a line of summary.md, per input
    over its cases with particles; results without them (earlier cases) give no line."""
    results = {}
    for c in cases(settings):
        H = np.array([sdof(0.01) for _ in range(6)])
        results[c] = {"frequency": F, "H": H, "coherence": np.full(H.shape, 0.999), "wall_time_s": 1.0,
                      "nperseg": 1000, "nfft": 1024, "representative_cells": np.nan if c.fill == 0 else (7.0 if c.input in "xz" else 14.0)}
    ds = assemble(results, settings)
    assert float(ds["representative_cells"].sel(input="z", fill=0.5, seed=1)) == 7
    assert np.isnan(ds["representative_cells"].sel(input="rz", fill=0.0)).all()
    write_all(ds, tmp_path / "with")
    assert ("- Representative cells simulated per input: x 7; z 7; rx 14; rz 14."
            in (tmp_path / "with" / "summary.md").read_text())
    for r in results.values():
        del r["representative_cells"]
    write_all(assemble(results, settings), tmp_path / "without")
    assert "Representative cells" not in (tmp_path / "without" / "summary.md").read_text()

"""Figures: they take computed results and draw them (matplotlib imported lazily, Agg backend).

* the paper's Figs. 3-14, one per input-output pair, one curve per fill fraction:
  :func:`figure_data` computes what a figure shows (pure, from the Dataset), :func:`plot_pair`
  draws it and :func:`paper_figures` writes all twelve;
* with excitation levels, :func:`level_figures`: the family of FRFs over level and the
  damper's characteristic curves (peak and equivalent damping against level);
* :func:`plot_transmissibility`: log magnitudes of a few complex FRFs (``mgsp linear-frf``);
* :func:`plot_cell_energy`: the energy ledger of a shaken-cell run over time (``mgsp cell``);
* :func:`plot_system`: a system co-simulation (``mgsp system``): payload and table response,
  interface power and work.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.results import LABEL, PAPER_FIGURE, PAPER_PAIRS

__all__ = ["FigureData", "figure_data", "level_figures", "paper_figures", "plot_cell_energy", "plot_pair",
           "plot_system", "plot_transmissibility"]


def _pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass(frozen=True)
class FigureData:
    """Curves of one figure.

    Attributes
    ----------
    input, output : str
        Axes of the pair.
    frequency : ndarray, shape (n_f,)
        [Hz].
    magnitude : dict of float -> ndarray, shape (n_f,)
        ``|H|`` per fill fraction [m/m or rad/rad].
    title : str
    figure : int
        The paper's figure number.
    settled : dict of float -> ndarray of bool, shape (n_f,)
        Per fill, whether each step settled (a stepped sine; empty for a swept sine).
    beyond : set of float
        Fills whose case leaves the operating envelope (drawn dashed).
    """

    input: str
    output: str
    frequency: np.ndarray
    magnitude: dict
    title: str
    figure: int
    settled: dict
    beyond: frozenset = frozenset()


def figure_data(ds, input_axis: str, output_axis: str, grid_point: dict | None = None) -> FigureData:
    """The curves of the pair (input_axis -> output_axis) from a results Dataset."""
    h = ds["H"].sel(input=input_axis, output=output_axis)
    grid = {g: (grid_point or {}).get(g, h[g].values[0]) for g in h.dims if g not in ("fill", "frequency")}
    h = h.sel(grid)
    mags = {float(f): np.abs(h.sel(fill=f).values) for f in ds["fill"].values}
    settled = {}
    if "step_settled" in ds:
        ok = ds["step_settled"].sel(input=input_axis, **grid)
        settled = {float(f): ok.sel(fill=f).values.astype(bool) for f in ds["fill"].values}
    beyond = frozenset()
    if "within_envelope" in ds:
        inside = ds["within_envelope"].sel(input=input_axis, **grid)
        beyond = frozenset(float(f) for f in ds["fill"].values if not bool(inside.sel(fill=f)))
    fig = PAPER_FIGURE.get((input_axis, output_axis), 0)
    title = f"|{LABEL[output_axis]}/{LABEL[input_axis]}|: base {LABEL[input_axis]} input, payload CM {LABEL[output_axis]}"
    return FigureData(input_axis, output_axis, ds["frequency"].values, mags, title, fig, settled, beyond)


def plot_pair(data: FigureData, path: str | Path, note: str = "", zero_fill_label: str = "no particles") -> Path:
    """Log magnitude over frequency, one curve per fill fraction; writes a PNG."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    open_label = "open marker: step not settled"
    for fill, mag in data.magnitude.items():
        has = np.isfinite(mag)  # nan: no step of this case there (refined peaks)
        marker = "o" if has.sum() <= 100 else None  # stepped sines: show the steps
        label = zero_fill_label if fill == 0 else f"{100 * fill:g} % fill"
        out = fill in data.beyond
        (line,) = ax.semilogy(data.frequency[has], mag[has], lw=1.1, marker=marker, ms=3,
                              ls="--" if out else "-", label=label + (" (beyond the envelope)" if out else ""))
        bad = has & ~data.settled[fill] if fill in data.settled else np.zeros(mag.size, dtype=bool)
        if bad.any() and fill > 0:
            ax.semilogy(data.frequency[bad], mag[bad], ls="none", marker="o", ms=5, mfc="white",
                        mec=line.get_color(), label=open_label)
            open_label = None
    ax.set_xlabel("frequency [Hz]")
    unit = "rad/rad" if data.input.startswith("r") else "m/m"
    ax.set_ylabel(f"|{LABEL[data.output]}/{LABEL[data.input]}| [{unit}]")
    ax.set_title((f"(cf. paper Fig. {data.figure}) " if data.figure else "") + data.title, fontsize=9)
    if data.frequency.size > 1:  # one step: matplotlib centres the point itself
        ax.set_xlim(data.frequency[0], data.frequency[-1])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if note:
        fig.text(0.01, 0.01, "\n".join(textwrap.wrap(note, 140)), fontsize=6, alpha=0.7)
    fig.tight_layout(rect=(0, 0.05 if note else 0, 1, 1))
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def paper_figures(ds, out_dir: str | Path) -> list[Path]:
    """The paper's Figs. 3-14 for the inputs present in the Dataset; returns the PNG paths.
    With levels, one set per level in ``level_<value>/`` and the level figures
    (:func:`level_figures`) beside them."""
    out_dir = Path(out_dir)
    if "level" in ds.dims:
        paths = []
        for v in ds["level"].values:
            paths += paper_figures(ds.sel(level=v), out_dir / f"level_{float(v):.6g}")
        return paths + level_figures(ds, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs = set(str(i) for i in ds["input"].values)
    note = ds.attrs.get("excitation", "")
    zero = "no particles"
    if "exact" in ds and 0.0 in ds["fill"].values and bool(ds["exact"].sel(fill=0.0).all()):
        zero = "no particles (exact: linear model)"
    paths = []
    for i, o in PAPER_PAIRS:
        if i in inputs:
            d = figure_data(ds, i, o)
            paths.append(plot_pair(d, out_dir / f"fig{d.figure:02d}_{o}_over_{i}.png", note, zero))
    return paths


def plot_transmissibility(f_hz: np.ndarray, curves: dict, title: str, path: str | Path,
                          ylabel: str = "|transmissibility| [-]") -> Path:
    """Log magnitude over frequency f_hz (n_f,) [Hz], one curve per entry of ``curves``
    (label -> complex (n_f,)); writes a PNG."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for label, h in curves.items():
        ax.semilogy(f_hz, np.abs(h), label=label, lw=1.2)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_cell_energy(result, path: str | Path) -> Path:
    """Energy over time [J] of a :class:`~mgsp_core.particles.cell_experiment.CellResult`; writes a PNG."""
    plt = _pyplot()
    h = result.history
    fig, ax = plt.subplots(figsize=(7, 4.2))
    if len(h):
        t = h[:, 0]
        e = h[:, 5:10].sum(axis=1)
        ax.plot(t, h[:, 1], label="work by the walls")
        ax.plot(t, h[:, 2], label="dissipated, normal")
        ax.plot(t, h[:, 3], label="dissipated, tangential")
        if abs(h[-1, 4]) > 0:
            ax.plot(t, h[:, 4], label="dissipated, rolling")
        ax.plot(t, e - e[0], label="particle energy change (from first sample)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("energy [J]")
    x = result.experiment
    ax.set_title(f"fill {x.fill_fraction:g}, {x.axis}, {x.amplitude_m:g} m at {x.frequency_hz:g} Hz, "
                 f"{result.settings['particles']} particles")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def _level_axis_label(ds, input_axis: str) -> str:
    """The level axis's label for an input: its kind and unit (from ``level_kind``)."""
    rot = input_axis.startswith("r")
    if ds["level"].attrs.get("level_kind") == "acceleration":
        return "top platform rim's base acceleration amplitude [g]" if rot else "base acceleration amplitude [g]"
    return f"base {'rotation' if rot else 'displacement'} amplitude [{'rad' if rot else 'm'}]"


def level_figures(ds, out_dir: str | Path) -> list[Path]:
    """With levels: per direct pair and fill the family of ``|H|`` over level
    (``family_<in>_fill<%>.png``), and per direct pair the characteristic curves, peak
    ``|H|`` and the equivalent damping ratios against level, one curve per fill
    (``level_<in>.png``); members beyond the operating envelope are drawn dashed (family)
    or crossed (curves); returns the PNG paths."""
    from harness.results import first_of_other_dims, level_characteristics, levels_beyond

    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ch = level_characteristics(ds)
    rest = first_of_other_dims(ch["peak"], ("level", "fill", "input"))
    f = ds["frequency"].values
    levels = ds["level"].values.astype(float)
    paths = []
    for i in ds["input"].values:
        unit = _level_axis_label(ds, i)
        for fill in ds["fill"].values:
            fig, ax = plt.subplots(figsize=(7.0, 4.5))
            for v, out in zip(ds["level"].values, levels_beyond(ds, i, fill, rest)):
                mag = np.abs(ds["H"].sel(input=i, output=i, fill=fill, level=v, **rest).values)
                has = np.isfinite(mag)
                ax.semilogy(f[has], mag[has], lw=1.1, marker="o" if has.sum() <= 100 else None, ms=3,
                            ls="--" if out else "-",
                            label=f"{float(v):g}" + (" (beyond the envelope)" if out else ""))
            ax.set_xlabel("frequency [Hz]")
            ax.set_ylabel(f"|{LABEL[i]}/{LABEL[i]}|")
            ax.set_title(f"{LABEL[i]} input, {100 * float(fill):g} % fill: the family over level", fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8, title=unit, title_fontsize=7)
            fig.tight_layout()
            path = out_dir / f"family_{i}_fill{100 * float(fill):02.0f}.png"
            fig.savefig(path, dpi=120)
            plt.close(fig)
            paths.append(path)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.0, 4.2))
        beyond_label = "beyond the operating envelope"
        for fill in ds["fill"].values:
            c = ch.sel(input=i, fill=fill, **rest)
            label = f"{100 * float(fill):g} % fill"
            (line,) = a1.loglog(levels, c["peak"].values, marker="o", label=label)
            a2.loglog(levels, c["zeta_peak"].values, marker="o", color=line.get_color(),
                      label=f"{label}, 1/(2|H|)")
            a2.loglog(levels, c["zeta_half_power"].values, marker="s", ls="--", color=line.get_color(),
                      label=f"{label}, half power")
            out = levels_beyond(ds, i, fill, rest)
            if out.any():
                for ax, y in ((a1, c["peak"].values), (a2, c["zeta_peak"].values)):
                    ax.loglog(levels[out], y[out], ls="none", marker="x", ms=10, color="k", label=beyond_label)
                beyond_label = None
        for ax, name in ((a1, f"peak |{LABEL[i]}/{LABEL[i]}|"), (a2, "equivalent damping ratio")):
            ax.set_xlabel(unit)
            ax.set_ylabel(name)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(f"{LABEL[i]} input: the damper against excitation level", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"level_{i}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_system(run, path: str | Path, title: str = "") -> Path:
    """Three panels over time of a :class:`harness.system.SystemRun`: the vertical acceleration
    of the table's interface point and of the payload CM [m/s^2], their pitch accelerations
    [rad/s^2], and the power [W] and work [J] the table delivers to the isolator; writes a PNG."""
    plt = _pyplot()
    t = run.time
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, k, unit, label in ((axes[0], 14, "m/s$^2$", "z"), (axes[1], 16, "rad/s$^2$", "ry")):
        ax.plot(t, run.table[k], lw=0.9, label=f"table (isolator base), {label}")
        ax.plot(t, run.payload[k], lw=0.9, label=f"payload CM, {label}")
        ax.set_ylabel(f"acceleration {label} [{unit}]")
        ax.legend(fontsize=8, loc="upper left")
        ax.grid(alpha=0.3)
    axes[2].plot(t, run.interface_power, lw=0.8, label="power into the isolator [W]")
    axes[2].set_ylabel("power [W]")
    work = axes[2].twinx()
    work.plot(t, run.interface_work, color="k", lw=1.2, label="work done on the isolator [J]")
    if run.particle_dissipated_energy[-1] > 0:
        work.plot(t, run.particle_dissipated_energy, color="C3", lw=1.2, label="dissipated by the particles [J]")
    work.set_ylabel("energy [J]")
    lines = axes[2].get_legend_handles_labels()
    more = work.get_legend_handles_labels()
    axes[2].legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="upper left")
    axes[2].grid(alpha=0.3)
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(title or f"MGSP on a shaker table, libcosim, step {run.step_size_s:g} s", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path

"""The system co-simulation: the MGSP FMU on a shaker table, run by libcosim from an SSP file.

* :func:`prepare_system` -- a runnable copy of an example folder (its ``SystemStructure.ssd``)
  with the three FMUs it names built next to it: ``ShakerDrive.fmu`` and ``ShakerTable.fmu``
  (:mod:`fmu_src.system_builder`) and ``MGSP.fmu`` (:func:`harness.master.ensure_fmu`).
* :func:`run_system` -- load the SSD into libcosim (``libcosimpy``), override parameters, step
  with a fixed communication step and return the records (:class:`SystemRun`).

libcosim's fixed-step algorithm is a Jacobi scheme: every FMU steps from t_k to t_k + h with
the inputs its connections gave at t_k, so the loop table motion -> isolator -> reaction ->
table closes with one communication step of delay (see ``docs/system.md``).
"""

from __future__ import annotations

import shutil
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mgsp_core.interface import PAYLOAD_OUTPUTS, REACTION_OUTPUTS
from mgsp_core.structure.linear import TABLE_MOTION
from mgsp_core.validation import InputError, fail

__all__ = ["SSD_NAME", "SystemRun", "default_example", "libcosimpy_modules", "prepare_system", "run_system"]

#: the system structure file of an example folder
SSD_NAME = "SystemStructure.ssd"
#: component names in the example's SSD
ISOLATOR, TABLE, DRIVE = "mgsp", "table", "drive"
_ENERGIES = ("particle_dissipated_energy", "particle_kinetic_energy")
_DRIVE_OUT = ("force_x", "force_y", "force_z")


def libcosimpy_modules():
    """libcosimpy's modules (CosimEnums, CosimExecution, CosimLogging, CosimObserver), or an
    ImportError that names the fix."""
    try:
        from libcosimpy import CosimEnums, CosimExecution, CosimLogging, CosimObserver
    except ImportError as exc:
        raise ImportError("the system co-simulation needs libcosimpy (libcosim's Python package), which "
                          f"is not installed ({exc}); install it with: pip install 'mgsp[system]' "
                          "(or pip install libcosimpy)") from None
    return CosimEnums, CosimExecution, CosimLogging, CosimObserver


def default_example() -> Path:
    """The shipped example folder, ``examples/system`` of the source tree (or of the working
    directory, for an installed copy run from a clone)."""
    for base in (Path(__file__).resolve().parents[1], Path.cwd()):
        folder = base / "examples" / "system"
        if (folder / SSD_NAME).is_file():
            return folder
    raise InputError(f"path: no examples/system/{SSD_NAME} next to the package or in {Path.cwd()}; "
                     "give the folder of the repository's examples/system")


def prepare_system(example_dir: str | Path, out_dir: str | Path, cache_dir: str | Path | None = None) -> Path:
    """Copy the example's SSD into `out_dir` and build its FMUs there; returns the SSD's path.

    Parameters
    ----------
    example_dir : path
        A folder holding ``SystemStructure.ssd`` (its components: ShakerDrive.fmu,
        ShakerTable.fmu, MGSP.fmu).
    out_dir : path
        The runnable copy (created).
    cache_dir : path, optional
        Cache root for MGSP.fmu (default :func:`mgsp_core.cache.root`).
    """
    from fmu_src.system_builder import build_drive, build_table
    from harness.master import ensure_fmu

    src = Path(example_dir) / SSD_NAME
    if not src.is_file():
        fail("path", str(example_dir), f"must be a folder holding {SSD_NAME}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(src, out / SSD_NAME)
    build_drive(out)
    build_table(out)
    shutil.copy(ensure_fmu(cache_dir), out / "MGSP.fmu")
    return out / SSD_NAME


@dataclass(frozen=True)
class SystemRun:
    """Records of one system run at the communication points.

    Attributes
    ----------
    time : (n,) communication points from 0 [s]
    payload : (18, n) payload CM displacement, velocity, acceleration (:data:`PAYLOAD_OUTPUTS`)
        [m, m/s, m/s^2; rad, rad/s, rad/s^2]
    table : (18, n) the table's interface-point motion, the isolator's base motion (same units)
    reaction : (6, n) force [N] and moment [N m] the isolator exerts on the table, about the
        interface point, from static equilibrium
    drive : (3, n) the shaker's drive force [N]
    particle_dissipated_energy, particle_kinetic_energy : (n,) [J]
    step_size_s : the communication step [s]
    wall_time_s : wall time of loading, initialisation and stepping [s]
    """

    time: np.ndarray
    payload: np.ndarray
    table: np.ndarray
    reaction: np.ndarray
    drive: np.ndarray
    particle_dissipated_energy: np.ndarray
    particle_kinetic_energy: np.ndarray
    step_size_s: float
    wall_time_s: float

    @property
    def interface_power(self) -> np.ndarray:
        """(n,) power the table delivers to the isolator [W]: -R . v_base (force times velocity
        plus moment times angular velocity)."""
        return -np.einsum("in,in->n", self.reaction, self.table[6:12])

    @property
    def interface_work(self) -> np.ndarray:
        """(n,) work done by the table on the isolator since t = 0 [J] (trapezoidal rule on the
        communication points)."""
        p = self.interface_power
        return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(self.time))])


def _variables(execution, index: int) -> dict:
    return {v.name.decode(): v for v in execution.slave_variables(index)}


def _samples(observer, index: int, reference: int, n_steps: int) -> list:
    """The n_steps + 1 samples of one variable, t = 0 included (libcosimpy 0.0.6 returns one
    sample fewer than recorded when the series starts at step 0, so the last is read apart)."""
    head = observer.time_series_real_samples(index, reference, 0, n_steps + 1)
    tail = observer.time_series_real_samples(index, reference, n_steps, 1)
    values = list(head[2][:n_steps]) + list(tail[2])
    if len(values) != n_steps + 1 or tail[1] != [n_steps]:
        raise RuntimeError(f"libcosim recorded {len(values)} samples, expected {n_steps + 1}")
    return values


def _check_overrides(parameters: dict) -> None:
    """Refuse invalid start values before libcosim sees them: libcosim ends the whole process
    when an FMU refuses its parameters at initialisation."""
    from mgsp_core.interface import PARAMETERS, design_from_parameters

    iso = {k.partition(".")[2]: v for k, v in parameters.items()
           if k.partition(".")[0] == ISOLATOR and k.partition(".")[2] in PARAMETERS}
    design_from_parameters({k: PARAMETERS[k].kind(v) for k, v in iso.items()})
    for key in (f"{DRIVE}.frequency", f"{DRIVE}.ramp_time"):
        if key in parameters and not float(parameters[key]) >= 0:
            fail(key, parameters[key], "must be >= 0")
    if f"{TABLE}.extrapolation" in parameters and parameters[f"{TABLE}.extrapolation"] not in (0, 1):
        fail(f"{TABLE}.extrapolation", parameters[f"{TABLE}.extrapolation"], "must be 0 (hold) or 1 (linear)")


def run_system(ssd_path: str | Path, stop_time: float, step_size: float,
               parameters: dict | None = None) -> SystemRun:
    """Run a prepared system (:func:`prepare_system`) from 0 to `stop_time` through libcosim.

    Parameters
    ----------
    ssd_path : path
        The prepared ``SystemStructure.ssd``.
    stop_time : float
        End time [s].
    step_size : float
        Communication step [s] (libcosim's fixed step, whole nanoseconds).
    parameters : dict, optional
        ``{"component.variable": value}`` start values that override the SSD's, e.g.
        ``{"mgsp.fill_fraction": 0.0, "drive.frequency": 40.0}``.

    Returns
    -------
    SystemRun
    """
    CosimEnums, CosimExecution, CosimLogging, CosimObserver = libcosimpy_modules()
    step_ns = round(step_size * 1e9)
    if not (step_size > 0 and step_ns > 0 and abs(step_ns - step_size * 1e9) < 1e-3):
        fail("step_size", step_size, "must be > 0 s and a whole number of nanoseconds")
    n_steps = round(stop_time / step_size)
    if not (stop_time > 0 and n_steps >= 1):
        fail("stop_time", stop_time, f"must be at least one step of {step_size:g} s")
    _check_overrides(parameters or {})
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)
    t0 = _time.perf_counter()
    ex = CosimExecution.CosimExecution.from_ssp_file(str(ssd_path), step_size=step_ns)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    missing = {ISOLATOR, TABLE, DRIVE} - set(index)
    if missing:
        fail("ssd_path", str(ssd_path), f"must name the components {ISOLATOR}, {TABLE}, {DRIVE} "
             f"(missing {sorted(missing)})")
    variables = {c: _variables(ex, i) for c, i in index.items()}
    for key, value in (parameters or {}).items():
        component, _, name = key.partition(".")
        if component not in variables or name not in variables[component]:
            fail("parameter", key, f"must be component.variable with a component of {sorted(variables)}")
        v = variables[component][name]
        setter = {0: ex.real_initial_value, 1: ex.integer_initial_value, 2: ex.string_initial_value}[int(v.type)]
        cast = {0: float, 1: int, 2: str}[int(v.type)]
        setter(index[component], v.reference, cast(value))
    observer = CosimObserver.CosimObserver.create_time_series(buffer_size=n_steps + 2)
    ex.add_observer(observer=observer)
    reads = [(ISOLATOR, PAYLOAD_OUTPUTS + REACTION_OUTPUTS + _ENERGIES), (TABLE, TABLE_MOTION),
             (DRIVE, _DRIVE_OUT)]
    refs = [(index[c], variables[c][n].reference) for c, names in reads for n in names]
    real = CosimEnums.CosimVariableType.REAL
    for i, vr in refs:
        observer.start_time_series(i, vr, real)
    if not ex.simulate_until(n_steps * step_ns):
        from libcosimpy._internal import get_last_error_message

        raise RuntimeError(f"libcosim stopped before t = {stop_time:g} s: {get_last_error_message()}")
    rows = np.array([_samples(observer, i, vr, n_steps) for i, vr in refs])
    wall = _time.perf_counter() - t0
    return SystemRun(time=np.arange(n_steps + 1) * step_size, payload=rows[:18], reaction=rows[18:24],
                     particle_dissipated_energy=rows[24], particle_kinetic_energy=rows[25],
                     table=rows[26:44], drive=rows[44:47], step_size_s=step_size, wall_time_s=wall)

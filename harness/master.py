"""Drive the MGSP FMU through fmpy as a co-simulation master does.

* :func:`ensure_fmu` -- build ``MGSP.fmu`` on demand into a cache directory (once per
  content of ``mgsp_core`` and ``fmu_src``; a stale FMU is rebuilt).
* :class:`FmuMaster` -- one FMU instance reused for many runs: the FMU is extracted once,
  its model description read once, the instance created once and ``reset`` between runs;
  every run passes an explicit ``output_interval`` (the communication step), every stepped
  advance its step size.
* :func:`base_motion_input` -- the structured input array fmpy interpolates: the base
  displacement, velocity and acceleration of one axis from an
  :class:`harness.excitation.Excitation`.

The FMU takes the GIL for every call: parallel runs need separate processes, each with its
own :class:`FmuMaster` (see :mod:`harness.sweep`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mgsp_core import cache
from mgsp_core.interface import AXES

__all__ = ["FmuMaster", "RunRecord", "base_motion_input", "ensure_fmu",
           "source_digest"]

#: FMI variable type -> (Python type of its values, the FMU2Slave setter), for the types the
#: FMU's parameters have
_TYPES = {"Real": (float, "setReal"), "Integer": (int, "setInteger"), "String": (str, "setString")}


def source_digest() -> str:
    """Digest of the sources packed into the FMU (mgsp_core, fmu_src): see :mod:`mgsp_core.cache`."""
    import fmu_src
    import mgsp_core

    return cache.source_digest(*(Path(p.__file__).resolve().parent for p in (mgsp_core, fmu_src)))


def ensure_fmu(cache_dir: str | Path | None = None) -> Path:
    """Path of an up-to-date ``MGSP.fmu`` in ``cache_dir/fmu-<digest>/``, built if absent.

    Parameters
    ----------
    cache_dir : path, optional
        Cache root; default :func:`mgsp_core.cache.root`.

    Returns
    -------
    Path
        The FMU file.
    """
    from fmu_src.builder import build

    root = Path(cache_dir) if cache_dir is not None else cache.root()
    target = root / f"fmu-{source_digest()}" / "MGSP.fmu"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        built = build(Path(tmp))
        os.replace(built, target)  # atomic: concurrent builders leave one whole file
    return target


def base_motion_input(axis: str, excitation) -> np.ndarray:
    """Structured input for fmpy: ``time`` and all 18 base inputs, `axis` moving, the rest 0.

    A master must give the FMU the base displacement, velocity and acceleration together
    (it extrapolates inside a step by Taylor series); the other five axes are held at 0.

    Parameters
    ----------
    axis : {'x', 'y', 'z', 'rx', 'ry', 'rz'}
        Base input axis.
    excitation : harness.excitation.Excitation
        Base motion [m, m/s, m/s^2 or rad, rad/s, rad/s^2], shape (n,) each.

    Returns
    -------
    ndarray, structured, shape (n,)
    """
    if axis not in AXES:
        raise ValueError(f"axis must be one of {AXES}, got {axis!r}")
    names = [f"base_{k}{a}" for k in ("", "v", "a") for a in AXES]
    sig = np.zeros(excitation.time.size, dtype=[("time", float)] + [(n, float) for n in names])
    sig["time"] = excitation.time
    sig[f"base_{axis}"] = excitation.displacement
    sig[f"base_v{axis}"] = excitation.velocity
    sig[f"base_a{axis}"] = excitation.acceleration
    return sig


def _check_interval(h, name="output_interval") -> None:
    """Raise ValueError unless the communication step `h` [s] is a finite number > 0."""
    if not (h > 0 and np.isfinite(h)):
        raise ValueError(f"{name} must be a finite number > 0 s, got {h!r}")


@dataclass(frozen=True)
class RunRecord:
    """Time records of one run.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Communication points [s], from 0.
    outputs : dict of str -> ndarray, shape (n,)
        Recorded FMU outputs (SI units) at each communication point.
    wall_time_s : float
        Wall time of the run (initialisation included) [s].
    """

    time: np.ndarray
    outputs: dict
    wall_time_s: float


class FmuMaster:
    """One MGSP FMU instance, reused for many runs.

    Parameters
    ----------
    fmu_path : path
        ``MGSP.fmu``.
    unzip_dir : path, optional
        Where to extract it (default: a fresh temporary directory, removed by :meth:`close`).
    """

    def __init__(self, fmu_path: str | Path, unzip_dir: str | Path | None = None):
        from fmpy import extract, read_model_description

        self.fmu_path = Path(fmu_path)
        self._own_dir = unzip_dir is None
        self.unzip_dir = extract(str(self.fmu_path), unzipdir=None if unzip_dir is None else str(unzip_dir))
        self.model_description = read_model_description(self.unzip_dir)
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self._instance = None
        self.runs = 0

    def _fresh_instance(self):
        from fmpy import instantiate_fmu

        if self._instance is None:
            self._instance = instantiate_fmu(self.unzip_dir, self.model_description, "CoSimulation")
        else:
            self._instance.reset()
        return self._instance

    def run(self, input_signal: np.ndarray, outputs: list[str], output_interval: float,
            parameters: dict | None = None, stop_time: float | None = None,
            step_finished=None) -> RunRecord:
        """Simulate from 0 to `stop_time` with the given base motion and parameters.

        Parameters
        ----------
        input_signal : structured ndarray, shape (n,)
            From :func:`base_motion_input` (fmpy applies it at the start of every step,
            linearly interpolated; on the sample grid it is exact).
        outputs : list of str
            FMU output names to record.
        output_interval : float
            Communication step and output interval [s] (always passed to fmpy).
        parameters : dict, optional
            FMU parameter start values (``fill_fraction``, ``seed``, ...).
        stop_time : float, optional
            End time [s]; default the input's last sample time.
        step_finished : callable(float, recorder) -> bool, optional
            fmpy's callback after every communication step (progress; False stops the run).

        Returns
        -------
        RunRecord
        """
        import time as _time

        from fmpy import simulate_fmu

        _check_interval(output_interval)
        start = self._start_values(outputs, parameters)
        t_stop = float(input_signal["time"][-1]) if stop_time is None else float(stop_time)
        t0 = _time.perf_counter()
        instance = self._fresh_instance()
        res = simulate_fmu(self.unzip_dir, model_description=self.model_description,
                           fmu_instance=instance, start_time=0.0, stop_time=t_stop,
                           output_interval=output_interval, input=input_signal, output=list(outputs),
                           start_values=start, step_finished=step_finished)
        self.runs += 1
        wall = _time.perf_counter() - t0
        return RunRecord(np.array(res["time"]), {n: np.array(res[n]) for n in outputs}, wall)

    def stepper(self, inputs: list[str], outputs: list[str], parameters: dict | None = None):
        """Initialise a run and return a function that advances it sample by sample.

        For a master that decides the input as it goes (:func:`harness.stepped.measure_stepped`).
        The FMU is initialised as :meth:`run` (``fmpy.simulate_fmu``) does: the parameters set
        before initialisation (:meth:`_set_start_values`), the inputs 0 at t = 0.

        Parameters
        ----------
        inputs : list of str
            FMU input names, in the order of the rows of `u` below.
        outputs : list of str
            FMU output names, in the order of the rows returned.
        parameters : dict, optional
            FMU parameter start values.

        Returns
        -------
        advance : callable
            ``advance(u, h) -> y``: `u` (n_in, m) the input values at the next m communication
            points t_k (set before each ``doStep(t_k, h)``), `h` the communication step [s]
            (finite, > 0; it may change from call to call), `y` (n_out, m) the outputs at
            t_{k+1} = t_k + h. The communication points are kept as ``t0 + (k - k0) h`` from
            the last change of `h`, so a run at one `h` steps at exactly ``k h``.
        initial_output : ndarray, shape (n_out,)
            The outputs at t = 0.
        """
        start = self._start_values(list(inputs) + list(outputs), parameters)
        fmu = self._fresh_instance()
        fmu.setupExperiment(startTime=0.0)
        self._set_start_values(fmu, start)
        fmu.enterInitializationMode()
        in_vr = [self.variables[n].valueReference for n in inputs]
        out_vr = [self.variables[n].valueReference for n in outputs]
        fmu.setReal(in_vr, [0.0] * len(in_vr))
        fmu.exitInitializationMode()
        self.runs += 1
        step, grid = 0, [0.0, 0, None]  # steps done; (t0, k0, h) of the current step size

        def advance(u, h):
            nonlocal step
            if h != grid[2]:
                _check_interval(h, "h")
                if grid[2] is not None:
                    grid[:2] = grid[0] + (step - grid[1]) * grid[2], step
                grid[2] = h
            u = np.asarray(u, dtype=float)
            y = np.empty((len(out_vr), u.shape[1]))
            for j in range(u.shape[1]):
                fmu.setReal(in_vr, u[:, j].tolist())
                fmu.doStep(currentCommunicationPoint=grid[0] + (step - grid[1]) * h,
                           communicationStepSize=h)
                step += 1
                y[:, j] = fmu.getReal(out_vr)
            return y

        return advance, np.array(fmu.getReal(out_vr), dtype=float)

    def _start_values(self, names, parameters) -> dict:
        """Parameter start values typed as the FMU declares them, after checking that every
        name is a variable and every parameter a parameter (all of this FMU's are Real, Integer
        or String, :data:`_TYPES`)."""
        unknown = [n for n in list(names) + list(parameters or {}) if n not in self.variables]
        if unknown:
            raise ValueError(f"not variables of the FMU: {unknown}")
        not_parameters = [n for n in parameters or {} if self.variables[n].causality != "parameter"]
        if not_parameters:
            raise ValueError(f"not parameters of the FMU: {not_parameters}")
        return {k: _TYPES[self.variables[k].type][0](v) for k, v in (parameters or {}).items()}

    def _set_start_values(self, fmu, start: dict) -> None:
        """Set parameter start values on an instantiated FMU with its typed setters
        (``setReal``, ``setInteger``, ``setString``) and the value references of the model
        description, one variable at a time in model-description order, as
        ``fmpy.simulate_fmu`` does. In FMI 2.0 a parameter has an exact start value, so it is
        set before ``enterInitializationMode``."""
        for variable in self.model_description.modelVariables:
            if variable.name in start:
                setter = getattr(fmu, _TYPES[variable.type][1])
                setter([variable.valueReference], [start[variable.name]])

    def close(self) -> None:
        """Free the instance and remove an extraction made by this object."""
        if self._instance is not None:
            try:
                self._instance.freeInstance()
            finally:
                self._instance = None
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

"""The MGSP isolator as an FMI 2.0 co-simulation slave (pythonfmu); thin by design.

Base motion in (displacement, velocity, acceleration of the rigid base, 6 DOF each, at each
step start), payload CM motion and the reaction on the base out. All physics lives in
``mgsp_core`` (bundled in the FMU's resources); this module maps FMI variables to
:class:`mgsp_core.coupled.simulator.CoupledSimulator` and never lets an error take the host down:
a refused step returns fmi2Discard with a log message, an invalid parameter is refused at
initialisation with a message naming it and its range.

The module name is unique to this FMU (pythonfmu slaves share the host's interpreter).
"""

import importlib.util
import io
import json
import operator
import os
import shutil
import sys
from pathlib import Path


def _stable_package_path() -> None:
    """Import the bundled mgsp_core from a content-addressed copy in the project's cache
    (:mod:`mgsp_core.cache`, loaded from the bundle by path), so that numba's on-disk cache
    (keyed by source path) survives the master's temporary extraction. A host that already
    imported mgsp_core keeps its own."""
    if "mgsp_core" in sys.modules:
        return
    src = Path(__file__).resolve().parent / "mgsp_core"
    if not src.is_dir():
        return
    spec = importlib.util.spec_from_file_location("_mgsp_fmu_cache", src / "cache.py")
    cache = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cache)
    root = cache.root() / "fmu" / cache.source_digest(src)
    try:
        if not (root / "mgsp_core").is_dir():
            tmp = root.with_name(root.name + f".tmp{os.getpid()}")
            shutil.copytree(src, tmp / "mgsp_core", ignore=shutil.ignore_patterns("__pycache__"))
            try:
                tmp.rename(root)
            except OSError:  # another process won the race
                shutil.rmtree(tmp, ignore_errors=True)
        sys.path.insert(0, str(root))
    except OSError:
        pass  # read-only cache: import from the resources (numba then recompiles)


_stable_package_path()

import numpy as np  # noqa: E402
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from mgsp_core.config import default_design  # noqa: E402
from mgsp_core.interface import (  # noqa: E402
    BASE_INPUTS,
    CONFIG_FILE,
    LEG_OUTPUTS,
    PARAMETERS,
    PAYLOAD_OUTPUTS,
    REACTION_OUTPUTS,
    design_from_parameters,
    unit_of,
)

_OUT = PAYLOAD_OUTPUTS + REACTION_OUTPUTS


class MGSP(Fmi2Slave):
    """Particle-damped modified Gough-Stewart vibration isolator (FEM + DEM)."""

    author = "MGSP team"
    description = ("Modified Gough-Stewart isolator with a particle-damped honeycomb top platform: "
                   "base motion in, payload CM motion and base reaction out (SI units)")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = default_design()
        setattr(self, CONFIG_FILE, "")
        for p in PARAMETERS.values():
            setattr(self, p.name, getattr(getattr(d, p.section), p.field))
        for names in BASE_INPUTS:
            for n in names:
                setattr(self, n, 0.0)
        self._out = np.zeros(24)
        self._inp = np.zeros((3, 6))
        self._read_inputs = operator.attrgetter(*[n for names in BASE_INPUTS for n in names])
        self._sim = None
        for names in BASE_INPUTS:
            for n in names:
                self.register_variable(Real(n, causality=Fmi2Causality.input, start=0.0,
                                            description=f"base {n[5:]} [{unit_of(n)}]"))
        for k, n in enumerate(_OUT):
            self.register_variable(Real(n, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda k=k: float(self._out[k])))
        self.register_variable(Real("particle_dissipated_energy", causality=Fmi2Causality.output,
                                    getter=lambda: self._sim.particle_dissipation() if self._sim else 0.0))
        self.register_variable(Real("particle_kinetic_energy", causality=Fmi2Causality.output,
                                    getter=lambda: self._sim.particle_kinetic_energy() if self._sim else 0.0))
        self._legs = np.zeros(len(LEG_OUTPUTS))
        for k, n in enumerate(LEG_OUTPUTS):
            self.register_variable(Real(n, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda k=k: float(self._legs[k])))
        self.register_variable(Integer("contact_count", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       getter=lambda: self._sim.contact_count() if self._sim else 0))
        for p in PARAMETERS.values():
            cls = Integer if p.kind is int else Real
            self.register_variable(cls(p.name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(String(CONFIG_FILE, causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))

    # ---------------------------------------------------------------- life cycle
    def _design(self):
        return design_from_parameters({name: getattr(self, name) for name in PARAMETERS},
                                      getattr(self, CONFIG_FILE))

    def exit_initialization_mode(self):
        from mgsp_core.coupled.simulator import CoupledSimulator, StepRefused

        self._input_error = StepRefused
        try:
            self._sim = CoupledSimulator(self._design())
        except Exception as exc:
            self.log(f"MGSP initialisation refused: {exc}", Fmi2Status.error)
            raise
        self._out[:] = self._sim.out

    def do_step(self, current_time, step_size):
        if self._sim is None:
            self.log("doStep before initialisation", Fmi2Status.error)
            return False
        try:
            self._inp.flat[:] = self._read_inputs(self)
            self._out[:] = self._sim.step(step_size, self._inp)
            self._legs[:6], self._legs[6] = self._sim.leg_response()
        except self._input_error as exc:
            self.log(f"step at t = {current_time:.9g} s refused: {exc}", Fmi2Status.discard)
            return False
        except Exception as exc:  # never take the host down
            self.log(f"step at t = {current_time:.9g} s failed: {type(exc).__name__}: {exc}",
                     Fmi2Status.error)
            return False
        return True

    # ---------------------------------------------------------------- state
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["__sim__"] = None if self._sim is None else self._sim.get_state()
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        sim_state = state.pop("__sim__", None)
        super()._set_fmu_state(state)
        if sim_state is not None:
            if self._sim is None:
                from mgsp_core.coupled.simulator import CoupledSimulator

                self._sim = CoupledSimulator(self._design())
            self._sim.set_state(sim_state)
            self._out[:] = self._sim.out
            self._legs[:6], self._legs[6] = self._sim.leg_response()

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        state = dict(state)
        sim_state = state.pop("__sim__", None)
        buf = io.BytesIO()
        np.savez(buf, **(sim_state or {}))
        head = json.dumps({"vars": state, "sim": sim_state is not None}).encode()
        return len(head).to_bytes(8, "little") + head + buf.getvalue()

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        n = int.from_bytes(data[:8], "little")
        head = json.loads(data[8:8 + n].decode())
        state = head["vars"]
        if head["sim"]:
            with np.load(io.BytesIO(data[8 + n:]), allow_pickle=False) as z:
                state["__sim__"] = {k: z[k].copy() for k in z.files}
        else:
            state["__sim__"] = None
        return state

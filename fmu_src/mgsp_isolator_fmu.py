"""The MGSP isolator as an FMI 2.0 co-simulation slave (pythonfmu); thin by design.

Base motion in (displacement, velocity, acceleration of the rigid base, 6 DOF each, at each
step start), payload CM motion and the reaction on the base out. All physics lives in
``mgsp_core`` (bundled in the FMU's resources); this module maps FMI variables to
:class:`mgsp_core.coupled.simulator.CoupledSimulator` and never lets an error take the host down:
a refused step returns fmi2Discard with a log message, an invalid parameter is refused at
initialisation with a message naming it and its range.

The module name is unique to this FMU (pythonfmu slaves share the host's interpreter).
A self-contained FMU's packages (``resources/site-packages``) come after the host's on
``sys.path``: a host's own packages win, the bundle fills in what the host lacks. What stops
the FMU from starting (a missing or incompatible package, a bundle for another interpreter)
is named in one message with its fix, on stderr and through the FMI logger (pythonfmu does
not tell the slave whether logging is on).
"""

import importlib
import importlib.util
import io
import json
import operator
import sys
import sysconfig
import tempfile
from pathlib import Path

_RESOURCES = Path(__file__).resolve().parent


def _use_bundle() -> tuple[dict, str]:
    """Append the bundled packages to ``sys.path`` if they are for this interpreter. Returns the
    bundle's manifest ({} without a bundle) and why it is not used ('' if it is)."""
    manifest = _RESOURCES / "bundle.json"
    if not manifest.is_file():
        return {}, ""
    built = json.loads(manifest.read_text())
    here = {"implementation": sys.implementation.name,
            "python": f"{sys.version_info[0]}.{sys.version_info[1]}", "platform": sysconfig.get_platform(),
            "extension_suffix": sysconfig.get_config_var("EXT_SUFFIX")}
    if any(built.get(k) != v for k, v in here.items()):
        def name(i):
            return f"{i['implementation']} {i['python']} on {i['platform']} ({i['extension_suffix']} modules)"
        return built, f"its bundled packages are for {name(built)}, this process runs {name(here)}"
    site = str(_RESOURCES / "site-packages")
    if site not in sys.path:
        sys.path.append(site)
    return built, ""


def _cache_problem() -> str:
    """Why the project's cache (:mod:`mgsp_core.cache`, loaded from the resources by path) cannot
    be used ('' if it can): numba's compiled kernels, shared by every copy of the same sources
    whatever folder the master extracts the FMU to, and the settled packings live there."""
    src = _RESOURCES / "mgsp_core"
    if not src.is_dir():
        return ""
    spec = importlib.util.spec_from_file_location("_mgsp_fmu_cache", src / "cache.py")
    cache = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cache)
    try:
        cache.root().mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=cache.root()).close()
    except OSError as exc:
        return (f"MGSP cache directory {cache.root()} is not writable ({exc.strerror or exc}): "
                "every start compiles the kernels again (about a minute) and settles the "
                "particles again. Fix: set MGSP_CACHE to a writable directory.")
    return ""


def _import_requirements(built: dict, mismatch: str) -> tuple[str, list[str]]:
    """Import every package of ``requirements.txt`` (absent when the builder imports this
    script). Returns the one message naming each that failed, with the fix ('' if none did),
    and notes on what is used instead of the bundle."""
    req = _RESOURCES / "requirements.txt"
    if not req.is_file():
        return "", []
    names = [line.split("==")[0].strip() for line in req.read_text().splitlines()
             if line.strip() and not line.startswith("#")]
    missing, broken = [], []
    for name in names:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                missing.append(name)
            else:
                broken.append((name, exc))
        except Exception as exc:  # noqa: BLE001 (an ImportError of a version check, an OSError of a library)
            broken.append((name, exc))
    site = _RESOURCES / "site-packages"
    used = {n: (getattr(sys.modules[n], "__version__", "?"), Path(sys.modules[n].__file__).parent)
            for n in names if getattr(sys.modules.get(n), "__file__", None)}
    hosts = {n: f"{v} from {d.parent}" for n, (v, d) in used.items() if not d.is_relative_to(site)}
    notes = [f"MGSP.fmu does not use its bundled packages: {mismatch}; it uses the host's."] * bool(mismatch)
    notes += [f"MGSP.fmu uses the host's {n} {hosts[n]} (its bundle has {built['packages'][n]})"
              for n in hosts if built and not mismatch and used[n][0] != built["packages"][n]]
    if not (missing or broken):
        return "", notes
    what = [mismatch] if mismatch else []
    what += [f"this Python has no {', '.join(missing)}"] if missing else []
    what += [f"{n} does not import ({type(exc).__name__}: {exc})" for n, exc in broken]
    what += [f"the host's {n} {v} comes first" for n, v in hosts.items()] if built and not mismatch else []
    install = f"install the FMU's requirements into this Python (python -m pip install -r {req}"
    if mismatch:
        fix = (f"run it in {built['implementation']} {built['python']} on {built['platform']} (a "
               f"non-Python host: preload that libpython), or {install}, or pythonfmu deploy -f MGSP.fmu)")
    elif built:
        fix = f"{install}), or load the FMU in a process that does not have those packages"
    else:
        fix = (f"{install}, or pythonfmu deploy -f MGSP.fmu), or use a self-contained FMU "
               "(python build.py --self-contained)")
    return f"MGSP.fmu cannot start: {'; '.join(what)}. Fix: {fix}.", notes


def _report(message: str) -> None:
    """Write a message to stderr: a host without debug logging sees nothing else."""
    print(message, file=sys.stderr, flush=True)


_CACHE_PROBLEM = _cache_problem()
_START_PROBLEM, _WARNINGS = _import_requirements(*_use_bundle())
_WARNINGS += [_CACHE_PROBLEM] if _CACHE_PROBLEM else []
if _START_PROBLEM:
    _report(_START_PROBLEM)
    raise ImportError(_START_PROBLEM)

import numpy as np  # noqa: E402
from mgsp_wrapper_guard import RefusingSlave, refuse  # noqa: E402
from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real, String  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from mgsp_core.config import default_design  # noqa: E402
from mgsp_core.interface import (  # noqa: E402
    BASE_INPUTS,
    CONFIG_FILE,
    ENERGY_OUTPUTS,
    LEG_OUTPUTS,
    PARAMETERS,
    PAYLOAD_OUTPUTS,
    REACTION_OUTPUTS,
    design_from_parameters,
    unit_of,
)

_OUT = PAYLOAD_OUTPUTS + REACTION_OUTPUTS


class MGSP(RefusingSlave):
    """Particle-damped modified Gough-Stewart vibration isolator (FEM + DEM)."""

    author = "MGSP team"
    description = ("Modified Gough-Stewart isolator with a particle-damped honeycomb top platform: "
                   "base motion in, payload CM motion and base reaction out (SI units)")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for warning in _WARNINGS:
            self.log(warning, Fmi2Status.warning)
            _report(warning)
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
        for name, energy in ENERGY_OUTPUTS.items():  # for a master's interface energy balance
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        getter=lambda energy=energy: energy(self._sim) if self._sim else 0.0))
        self._legs = np.zeros(len(LEG_OUTPUTS))
        for k, n in enumerate(LEG_OUTPUTS):
            self.register_variable(Real(n, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        getter=lambda k=k: float(self._legs[k])))
        self.register_variable(Real("particle_overlap_max", causality=Fmi2Causality.output,
                                    getter=lambda: self._sim.max_overlap_ratio() if self._sim else 0.0))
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
        self._sim = CoupledSimulator(self._design())  # an invalid design is refused (RefusingSlave)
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
        if "__refused__" in state:
            refuse(self, f"fmi2SetFMUstate refused: {state['__refused__']}")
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
        """The state serialised by :meth:`_fmu_state_to_bytes`; bytes that are not one give a
        state that :meth:`_set_fmu_state` refuses (the wrapper calls this on the class, where
        an exception could not be refused safely)."""
        try:
            n = int.from_bytes(data[:8], "little")
            head = json.loads(data[8:8 + n].decode())
            state = head["vars"]
            if head["sim"]:
                with np.load(io.BytesIO(data[8 + n:]), allow_pickle=False) as z:
                    state["__sim__"] = {k: z[k].copy() for k in z.files}
            else:
                state["__sim__"] = None
        except Exception as exc:  # noqa: BLE001
            return {"__refused__": f"not a serialised MGSP state ({type(exc).__name__}: {exc})"}
        return state

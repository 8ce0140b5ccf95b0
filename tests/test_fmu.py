"""The FMU: build, validation, three masters (fmpy, libcosim, a C host), state, bad input,
and equivalence with the linear reference at zero fill."""

import math
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import control
import numpy as np
import pytest
from conftest import compile_c_host, fit, tapered_sine
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from harness.excitation import linear_sweep
from harness.frf import WelchSettings, estimate_frf
from mgsp_core.interface import AXES
from mgsp_core.structure.linear import displacement_system

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.fmu


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    from fmu_src.builder import build

    return build(tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="session")
def md(fmu):
    return read_model_description(fmu)


class Slave:
    """One FMU instance driven step by step through fmpy's FMU2Slave."""

    def __init__(self, fmu, md, unzip, name="mgsp", **params):
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate(loggingOn=True)  # pythonfmu passes on no message otherwise, errors included
        self.params = params
        self.start()

    def start(self):
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for k, v in self.params.items():
            if isinstance(v, str):
                self.s.setString([self.vr[k]], [v])
            elif isinstance(v, int):
                self.s.setInteger([self.vr[k]], [v])
            else:
                self.s.setReal([self.vr[k]], [v])
        self.s.exitInitializationMode()
        self.t = 0.0

    def step(self, h, values: dict):
        self.s.setReal([self.vr[k] for k in values], list(values.values()))
        self.s.doStep(self.t, h)
        self.t += h

    def get(self, names):
        return self.s.getReal([self.vr[n] for n in names])

    def free(self):
        self.s.terminate()
        self.s.freeInstance()


@pytest.fixture(scope="session")
def unzip(fmu, tmp_path_factory):
    d = extract(fmu, unzipdir=tmp_path_factory.mktemp("unzip"))
    return d


def sine_inputs(axis, amp, f_hz, t):
    w = 2 * math.pi * f_hz
    return {f"base_{axis}": amp * math.sin(w * t), f"base_v{axis}": amp * w * math.cos(w * t),
            f"base_a{axis}": -amp * w * w * math.sin(w * t)}


def test_model_description_is_valid(fmu, md):
    assert validate_fmu(str(fmu)) == []
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["base_z"] == "m" and units["base_arx"] == "rad/s2" and units["base_fz"] == "N"
    assert units["base_mx"] == "N.m" and units["payload_vrz"] == "rad/s"
    names = {v.name for v in md.modelVariables}
    for a in AXES:
        assert {f"base_{a}", f"base_v{a}", f"base_a{a}", f"payload_{a}", f"payload_v{a}",
                f"payload_a{a}"} <= names
    with zipfile.ZipFile(fmu) as z:
        assert "resources/mgsp_core/coupled/simulator.py" in z.namelist()
        assert "resources/mgsp_isolator_fmu.py" in z.namelist()


@pytest.mark.parametrize("f_hz,h", [(10.0, 1e-4), (30.4, 1e-4), (100.0, 2e-5)])
def test_simulate_fmu_equals_linear_reference(fmu, reduced, f_hz, h):
    t, x, v, a = tapered_sine(f_hz, 1e-4, 3.0, h)
    sig = np.zeros(t.size, dtype=[("time", float), ("base_z", float), ("base_vz", float), ("base_az", float)])
    sig["time"], sig["base_z"], sig["base_vz"], sig["base_az"] = t, x, v, a
    res = simulate_fmu(fmu, stop_time=t[-1], output_interval=h, input=sig, output=["payload_z"])
    assert res["time"].size == t.size
    np.testing.assert_allclose(res["time"], t, atol=1e-9)
    u = np.zeros((6, t.size))
    u[2] = x
    y_ref = control.forced_response(displacement_system(reduced), t, u).outputs[2]
    window = (t > 1.0) & (t < 2.5)
    amp, ph = fit(t[window], res["payload_z"][window], f_hz)
    amp_ref, ph_ref = fit(t[window], y_ref[window], f_hz)
    assert amp == pytest.approx(amp_ref, rel=5e-3), f"amplitude at {f_hz} Hz"
    assert math.degrees(abs(ph - ph_ref)) < 0.5, f"phase at {f_hz} Hz"


@pytest.mark.parametrize("axis,out_axes", [("x", ("x", "y", "z")), ("z", ("x", "y", "z")),
                                           ("rx", ("rx", "ry", "rz")), ("rz", ("rx", "ry", "rz"))])
def test_swept_sine_frf_equals_linear_reference(fmu, md, design, axis, out_axes):
    """Paper-style sweep 5-300 Hz through fmpy, H1 (tfestimate defaults) of the FMU's output
    against H1 of the linear reference's response to the same input (zeta = 0.02 here to keep
    the ring-down short), wherever the coherence exceeds 0.99."""
    import dataclasses

    from mgsp_core.structure.modal import reduced_model

    h = 2e-5
    amp = 1e-4 if not axis.startswith("r") else 1e-3
    ex = linear_sweep(5.0, 300.0, 3.0, h, amp, t_ramp=0.05, t_tail=1.0)
    t = ex.time
    sig = np.zeros(t.size, dtype=[("time", float), (f"base_{axis}", float), (f"base_v{axis}", float),
                                  (f"base_a{axis}", float)])
    sig["time"], sig[f"base_{axis}"], sig[f"base_v{axis}"], sig[f"base_a{axis}"] = \
        t, ex.displacement, ex.velocity, ex.acceleration
    outs = [f"payload_{o}" for o in out_axes]
    res = simulate_fmu(fmu, stop_time=t[-1], output_interval=h, input=sig, output=outs,
                       start_values={"structural_damping_ratio": 0.02})
    rm = reduced_model(dataclasses.replace(
        design, structure=dataclasses.replace(design.structure, damping_ratio=0.02)))
    u = np.zeros((6, t.size))
    u[AXES.index(axis)] = ex.displacement
    y_ref = control.forced_response(displacement_system(rm), t, u).outputs
    settings = WelchSettings()
    for o, name in zip(out_axes, outs):
        fmu_est = estimate_frf(ex.displacement, res[name], h, settings)
        ref_est = estimate_frf(ex.displacement, y_ref[AXES.index(o)], h, settings)
        band = (fmu_est.frequency >= 5) & (fmu_est.frequency <= 300) & (ref_est.coherence > 0.99)
        if o == axis:
            assert band.sum() > 50, f"{o}/{axis}: too few coherent bins"
        # (a cross-axis output is compared wherever this input excites it coherently)
        err = np.abs(fmu_est.H[band] / ref_est.H[band] - 1.0)
        assert err.max() < 0.01, f"{o}/{axis}: FRF error {err.max():.4f} at {fmu_est.frequency[band][err.argmax()]:.1f} Hz"


def state_round_trip(s, n, inputs, read):
    """Run n steps of the inputs(t) given, save the state (and serialize it), run n more three
    times: straight on, after setFMUstate, after deSerializeFMUstate. Returns the three
    continuations of read()."""
    for k in range(n):
        s.step(1e-4, inputs(s.t))
    state = s.s.getFMUstate()
    blob = s.s.serializeFMUstate(state)
    t0 = s.t

    def continuation():
        s.t = t0
        ys = []
        for k in range(n):
            s.step(1e-4, inputs(s.t))
            ys.append(read())
        return np.array(ys)

    y1 = continuation()
    s.s.setFMUstate(state)
    y2 = continuation()
    s.s.setFMUstate(s.s.deSerializeFMUstate(blob))
    y3 = continuation()
    s.s.freeFMUstate(state)
    return y1, y2, y3


def test_state_save_restore_and_serialize_bitwise(fmu, md, unzip):
    s = Slave(fmu, md, unzip)
    y1, y2, y3 = state_round_trip(s, 200, lambda t: sine_inputs("z", 1e-4, 30.0, t),
                                  lambda: s.get(["payload_z", "payload_az", "base_fz"]))
    s.free()
    assert np.array_equal(y1, y2), "get/set FMU state"
    assert np.array_equal(y1, y3), "serialize/deserialize FMU state"


def test_nan_input_is_discarded_and_host_goes_on(fmu, md, unzip, capsys):
    s = Slave(fmu, md, unzip)
    s.step(1e-4, sine_inputs("x", 1e-4, 20.0, 0.0))
    before = s.get(["payload_x"])
    with pytest.raises(FMICallException) as err:
        s.step(1e-4, {"base_ay": float("nan")})
    assert err.value.status == 2  # fmi2Discard
    assert "base_ay = nan" in capsys.readouterr().out
    assert s.get(["payload_x"]) == before
    s.step(1e-4, {"base_ay": 0.0})
    assert math.isfinite(s.get(["payload_x"])[0])
    s.free()


def test_invalid_parameter_refused_at_initialisation(fmu, md, unzip, capsys):
    with pytest.raises(FMICallException):
        Slave(fmu, md, unzip, fill_fraction=1.5)
    out = capsys.readouterr().out
    assert "fill_fraction = 1.5" in out and "[0, 0.95]" in out


_REFUSING_HOST = """
import gc, sys
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
unzip, keep, md = sys.argv[1], sys.argv[2] == "keep", read_model_description(sys.argv[1])
vr = {v.name: v.valueReference for v in md.modelVariables}
misuses = () if keep else (lambda s: s.setReal([vr["contact_count"]], [1.0]),  # an Integer
                           lambda s: s.setFMUstate(s.deSerializeFMUstate(b"not a state")))
for k, misuse in enumerate([None] * 3 + list(misuses)):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"refused{k}")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    try:
        if misuse is None:
            s.setReal([vr["fill_fraction"]], [1.5])
        s.exitInitializationMode()
        if misuse is not None:
            misuse(s)
    except FMICallException as exc:
        print("status", exc.status)
    if not keep:  # else the instance, never freed, keeps the binary loaded (fmpy's FMU2Slave goes)
        s.freeInstance()
gc.collect()
if not keep:
    cls = sys.modules["mgsp_isolator_fmu"].MGSP
    print("instances", sum(type(o) is cls for o in gc.get_objects()))
    print("unowned references", sys.getrefcount(cls) - 1 - len(gc.get_referrers(cls)))
"""


def test_a_host_that_keeps_the_binary_loaded_exits_cleanly(unzip):
    """A Python host that exits with the FMU's binary still loaded (here: three refused
    instances never freed) exits cleanly, 16 times over: without mgsp_wrapper_guard's reset at
    the interpreter's exit, pythonfmu's static state is released twice at exit, and 3 of 24
    such exits ended in glibc's "corrupted double-linked list" (so this test would pass by
    chance with a probability of about 0.12)."""
    for run in range(16):
        proc = subprocess.run([sys.executable, "-c", _REFUSING_HOST, str(unzip), "keep"], capture_output=True,
                              text=True, timeout=600)
        assert proc.returncode == 0 and proc.stdout.count("status 4") == 3, \
            f"exit {run}: the host ended with {proc.returncode}: {proc.stderr[-2000:]}"


def test_refused_instances_are_freed_safely(unzip):
    """A master that frees each instance after its refused initialisation (three times over,
    in a process of its own), after a setReal of an Integer variable and after a state that is
    not one, goes on, and every refused instance is released exactly once: pythonfmu's wrapper
    releases the slave's objects once too often after an exception, which without the slave's
    compensation (mgsp_wrapper_guard) ends this host at the second free."""
    proc = subprocess.run([sys.executable, "-c", _REFUSING_HOST, str(unzip), "free"], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, f"the host ended with {proc.returncode}: {proc.stderr[-2000:]}"
    lines = proc.stdout.split("\n")
    assert lines.count("status 4") == 5, proc.stdout  # fmi2Fatal: pythonfmu's status for an exception
    assert "instances 0" in lines, proc.stdout
    assert "unowned references 0" in lines, proc.stdout


def test_two_instances_independent_and_reset_reproduces(fmu, md, unzip):
    a = Slave(fmu, md, unzip, name="a")
    b = Slave(fmu, md, unzip, name="b")
    ya, yb = [], []
    for k in range(300):
        a.step(1e-4, sine_inputs("z", 1e-4, 30.0, a.t))
        b.step(1e-4, {"base_z": 0.0})
        ya.append(a.get(["payload_z"])[0])
        yb.append(b.get(["payload_z"])[0])
    assert np.all(np.array(yb) == 0.0), "instance b saw instance a's input"
    a.s.reset()
    a.start()
    again = []
    for k in range(300):
        a.step(1e-4, sine_inputs("z", 1e-4, 30.0, a.t))
        again.append(a.get(["payload_z"])[0])
    assert np.array_equal(np.array(ya), np.array(again)), "reset reproduces the first run"
    a.free()
    b.free()


def _fmpy_reference(fmu, md, unzip, axis, n, h, amp, f_hz, out):
    s = Slave(fmu, md, unzip, name="ref")
    ys = []
    for k in range(n):
        s.step(h, sine_inputs(axis, amp, f_hz, k * h))
        ys.append(s.get([out])[0])
    s.free()
    return np.array(ys)


def test_libcosim_master(fmu, md, unzip):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    h, n, amp, f_hz = 1e-4, 400, 1e-4, 30.0
    step_ns = int(round(h * 1e9))
    ex = CosimExecution.from_step_size(step_size=step_ns)
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="mgsp"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    manip = CosimManipulator.create_override()
    ex.add_manipulator(manipulator=manip)
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    ys = []
    names = ["base_z", "base_vz", "base_az"]
    for k in range(n):
        vals = sine_inputs("z", amp, f_hz, k * h)
        manip.slave_real_values(idx, [vr[m] for m in names], [vals[m] for m in names])
        assert ex.step()
        ys.append(obs.last_real_values(idx, [vr["payload_z"]])[0])
    ref = _fmpy_reference(fmu, md, unzip, "z", n, h, amp, f_hz, "payload_z")
    np.testing.assert_allclose(ys, ref, rtol=1e-12, atol=1e-18)


def test_c_host(fmu, md, unzip, tmp_path):
    exe = compile_c_host(tmp_path)
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    env = dict(os.environ, LD_PRELOAD=str(libpython),
               PYTHONPATH=os.pathsep.join(p for p in sys.path if p and Path(p).is_dir()))
    h, n, amp, f_hz = 1e-4, 400, 1e-4, 30.0
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = Path(unzip) / "binaries" / "linux64" / "MGSP.so"
    uri = (Path(unzip) / "resources").as_uri()
    proc = subprocess.run([str(exe), str(lib), uri, md.guid,
                           f"{vr['base_z']},{vr['base_vz']},{vr['base_az']}", str(vr["payload_z"]),
                           repr(h), str(n), repr(amp), repr(f_hz)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "nan_refused=1" in proc.stderr
    ys = np.array([float(line.split(",")[1]) for line in proc.stdout.split()])
    assert ys.size == n
    ref = _fmpy_reference(fmu, md, unzip, "z", n, h, amp, f_hz, "payload_z")
    np.testing.assert_allclose(ys, ref, rtol=1e-12, atol=1e-18)


def test_state_with_particles_bitwise(fmu, md, unzip):
    """Particles, contact histories and all: get state, run, set state, run again; and through
    serialize / deserialize."""
    s = Slave(fmu, md, unzip, name="p", fill_fraction=0.25, representative_cells=7)
    outs = ["payload_z", "base_fz", "particle_dissipated_energy", "particle_kinetic_energy"]
    # the base Z at a (1 - cos(w t)), from rest without a jump, up to 0.8 g: the bed stays on the
    # floor and in contact, and awake (above the sleep limit of 0.5 g in every cycle). A sine's
    # start (a velocity jump) throws a 25 % bed up, after which it can touch nothing for tens
    # of milliseconds
    w = 2 * math.pi * 60.0
    a = 0.8 * 9.81 / w ** 2

    def on_the_floor(t):
        return {"base_z": a * (1 - math.cos(w * t)), "base_vz": a * w * math.sin(w * t),
                "base_az": a * w * w * math.cos(w * t)}

    y1, y2, y3 = state_round_trip(
        s, 50, on_the_floor, lambda: s.get(outs) + [s.s.getInteger([s.vr["contact_count"]])[0]])
    s.free()
    assert y1[-1, 2] > 0.0 and y1[:, 4].min() > 0, "particles dissipate and touch"
    assert np.array_equal(y1, y2), "get/set FMU state"
    assert np.array_equal(y1, y3), "serialize/deserialize FMU state"


def test_config_file_parameter(fmu, md, unzip, tmp_path, design, capsys):
    """A design file given as config_file is used (here: a heavier payload lowers the response
    above resonance); a missing one is refused at initialisation, naming the file."""
    import dataclasses

    from mgsp_core.config import save_design

    heavy = tmp_path / "heavy.toml"
    save_design(dataclasses.replace(design, payload=dataclasses.replace(design.payload, mass_kg=20.0)), heavy)

    def response(**params):
        s = Slave(fmu, md, unzip, name="cfg", **params)
        ys = []
        for k in range(300):
            s.step(1e-4, sine_inputs("z", 1e-4, 80.0, s.t))
            ys.append(s.get(["payload_az"])[0])
        s.free()
        return np.sqrt(np.mean(np.square(ys)))

    assert response(config_file=str(heavy)) < 0.8 * response(), \
        "the design file's heavier payload (RMS payload acceleration)"
    with pytest.raises(FMICallException):
        Slave(fmu, md, unzip, name="missing", config_file=str(tmp_path / "missing.toml"))
    assert "missing.toml" in capsys.readouterr().out


def test_deviated_design_fmu_equals_linear_reference(fmu, design):
    """A built isolator with random deviations (tolerance_seed 3: legs 1 % stiffness, joints
    0.1 mm, CM 1 mm, products of inertia 1e-3 kg m^2, set as FMU parameters) at zero fill:
    its Z response and the X/Z cross-axis response it now has equal python-control's
    model of the same deviated design (amplitude 0.5 %, phase 0.5 deg; zeta = 0.05)."""
    import dataclasses

    from mgsp_core.structure.modal import reduced_model

    params = {"tolerance_seed": 3, "leg_stiffness_tolerance": 0.01, "joint_position_tolerance": 1e-4,
              "cm_offset_tolerance": 1e-3, "inertia_product_tolerance": 1e-3, "structural_damping_ratio": 0.05}
    built = dataclasses.replace(design, structure=dataclasses.replace(design.structure, damping_ratio=0.05),
                                deviations=dataclasses.replace(design.deviations, seed=3, leg_stiffness_std=0.01,
                                                               joint_position_std_m=1e-4, cm_offset_std_m=1e-3,
                                                               inertia_product_std_kgm2=1e-3))
    f_hz, h = 30.0, 1e-4
    t, x, v, a = tapered_sine(f_hz, 1e-4, 1.5, h, t_ramp=0.2)
    sig = np.zeros(t.size, dtype=[("time", float), ("base_z", float), ("base_vz", float), ("base_az", float)])
    sig["time"], sig["base_z"], sig["base_vz"], sig["base_az"] = t, x, v, a
    res = simulate_fmu(fmu, stop_time=t[-1], output_interval=h, input=sig, output=["payload_z", "payload_x"],
                       start_values=params)
    u = np.zeros((6, t.size))
    u[2] = x
    ref = control.forced_response(displacement_system(reduced_model(built)), t, u).outputs
    window = (t > 0.9) & (t < 1.3)
    for name, row in (("payload_z", 2), ("payload_x", 0)):
        amp, ph = fit(t[window], res[name][window], f_hz)
        amp_ref, ph_ref = fit(t[window], ref[row][window], f_hz)
        assert amp == pytest.approx(amp_ref, rel=5e-3), name
        assert math.degrees(abs(ph - ph_ref)) < 0.5, name
    nominal = control.forced_response(displacement_system(reduced_model(design)), t, u).outputs
    assert fit(t[window], ref[0][window], f_hz)[0] > 1e3 * np.abs(nominal[0][window]).max(), \
        "the deviations couple Z into X"


def test_interface_energy_balance_from_the_fmu_outputs(fmu, design):
    """At zero fill a master can close the interface balance from the FMU's outputs alone: the
    work the base does, -integral of (reaction . base velocity), equals the change of
    `structure_energy` plus `structural_dissipated_energy` (1e-3 of the work; trapezoidal
    power at a 5e-5 s step; zeta = 0.02 so that both terms count)."""
    h, f_hz = 5e-5, 30.0
    t, x, v, a = tapered_sine(f_hz, 1e-4, 0.5, h, t_ramp=0.1)
    names = ("base_x", "base_vx", "base_ax", "base_rx", "base_vrx", "base_arx")
    sig = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in names])
    sig["time"] = t
    sig["base_x"], sig["base_vx"], sig["base_ax"] = x, v, a
    sig["base_rx"], sig["base_vrx"], sig["base_arx"] = 3 * x, 3 * v, 3 * a
    res = simulate_fmu(fmu, stop_time=t[-1], output_interval=h, input=sig,
                       start_values={"structural_damping_ratio": 0.02},
                       output=["base_fx", "base_mx", "structure_energy", "structural_dissipated_energy"])
    power = -(res["base_fx"] * v + res["base_mx"] * 3 * v)
    work = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(res["time"])))
    stored = res["structure_energy"][-1] - res["structure_energy"][0] + res["structural_dissipated_energy"][-1]
    assert res["structural_dissipated_energy"][-1] > 0.1 * abs(work)
    assert stored == pytest.approx(work, rel=1e-3)

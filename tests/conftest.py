"""Shared fixtures and helpers: designs and reduced models built once per test session,
tapered sine inputs and a sine fit."""

import dataclasses
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness.excitation import taper
from mgsp_core.config import Leg, default_design
from mgsp_core.structure.modal import reduced_model


def light_legs(design, hinge_diameter_m=None, factor=1e-3):
    """The design with legs `factor` times as heavy, optionally with thinner hinges."""
    leg = design.leg
    hinge = dataclasses.replace(leg.hinge, density_kg_m3=factor * leg.hinge.density_kg_m3)
    if hinge_diameter_m is not None:
        hinge = dataclasses.replace(hinge, diameter_m=hinge_diameter_m)
    return dataclasses.replace(design, leg=Leg(
        hinge=hinge,
        bellows=dataclasses.replace(leg.bellows, mass_kg=factor * leg.bellows.mass_kg),
        connector=dataclasses.replace(leg.connector, density_kg_m3=factor * leg.connector.density_kg_m3)))


@pytest.fixture(scope="session")
def design():
    return default_design()


@pytest.fixture(scope="session")
def reduced(design):
    return reduced_model(design)


def tapered_sine(f_hz, amp, t_end, h, t_ramp=0.5):
    """Time and base displacement, velocity and acceleration (n+1,) of a C2-tapered sine."""
    t = np.arange(int(round(t_end / h)) + 1) * h
    w = 2 * math.pi * f_hz
    g, dg, d2g = taper(t, t_end, t_ramp)
    s, c = np.sin(w * t), np.cos(w * t)
    return t, amp * g * s, amp * (dg * s + g * w * c), amp * (d2g * s + 2 * dg * w * c - g * w * w * s)


def shake(sim, n, h=1e-4, amp=2e-5, f_hz=30.0, axis=2):
    """The outputs (n, 24) of a coupled simulator after each of n steps of h [s] of a base sine
    of amp [m or rad] at f_hz [Hz] on one axis, continued from the simulator's time."""
    inp = np.zeros((3, 6))
    w = 2 * math.pi * f_hz
    ys = []
    for _ in range(n):
        t = sim.t
        inp[0, axis], inp[1, axis], inp[2, axis] = amp * math.sin(w * t), amp * w * math.cos(w * t), \
            -amp * w * w * math.sin(w * t)
        ys.append(sim.step(h, inp).copy())
    return np.array(ys)


def fit(t, y, f_hz):
    """Amplitude and phase [rad] of the least-squares sine at f_hz [Hz] through y(t)."""
    w = 2 * math.pi * f_hz
    c = np.linalg.lstsq(np.column_stack([np.sin(w * t), np.cos(w * t)]), y, rcond=None)[0]
    return np.hypot(*c), math.atan2(c[1], c[0])


def assert_close(actual, expected, *, rtol=0.0, atol=0.0, quantity):
    """assert_allclose whose failure message names the quantity."""
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=atol,
                               err_msg=f"{quantity} differs from its reference")


def central_difference(values, dt):
    """Second-order central difference of samples, shape (n - 2,)."""
    return (values[2:] - values[:-2]) / (2.0 * dt)


def second_difference(values, dt):
    """Second-order central second difference of samples, shape (n - 2,)."""
    return (values[2:] - 2.0 * values[1:-1] + values[:-2]) / dt**2


def compile_c_host(out_dir) -> Path:
    """The C master tests/c_host/mgsp_host.c compiled into out_dir (fmpy's FMI headers)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.fail("gcc is needed for the C-host test")
    import fmpy

    exe = Path(out_dir) / "mgsp_host"
    subprocess.run([gcc, "-O1", "-o", str(exe), str(Path(__file__).parent / "c_host" / "mgsp_host.c"),
                    "-I", str(Path(fmpy.__file__).parent / "c-code"), "-ldl", "-lm"], check=True)
    return exe

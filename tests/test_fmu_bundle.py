"""The FMU in hosts that lack the project's packages: the self-contained FMU runs with
particles in a virtual environment that has only fmpy and in a C host whose Python has no
site-packages at all; what stops an FMU from starting (a missing package, a bundle for another
Python, an unwritable cache) is named in one message on stderr with logging off."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from conftest import compile_c_host
from fmpy import extract, read_model_description

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "tests" / "bare_host" / "fmpy_host.py"
PARTICLES = ("fill_fraction=0.25", "representative_cells=7")  # as test_fmu's particle test (cached)
STEPS = 300
pytestmark = pytest.mark.fmu


@pytest.fixture(scope="session")
def bundled(tmp_path_factory):
    from fmu_src.builder import build

    return build(tmp_path_factory.mktemp("bundled"), self_contained=True)


@pytest.fixture(scope="session")
def bundled_dir(bundled, tmp_path_factory):
    return Path(extract(bundled, unzipdir=tmp_path_factory.mktemp("bundled_unzip")))


@pytest.fixture(scope="session")
def plain_dir(tmp_path_factory):
    from fmu_src.builder import build

    fmu = build(tmp_path_factory.mktemp("plain"))
    return Path(extract(fmu, unzipdir=tmp_path_factory.mktemp("plain_unzip")))


@pytest.fixture(scope="session")
def fmpy_python(tmp_path_factory):
    """The interpreter of a fresh virtual environment with only fmpy (and its requirements),
    installed by this environment's pip (10 s; 16 s with the venv's own pip)."""
    venv = tmp_path_factory.mktemp("venv") / "fmpy-only"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
                    "--disable-pip-version-check", f"fmpy=={version('fmpy')}"], check=True)
    return python


def run_host(python, unzipped, steps, *params, env=None):
    """Run the fmpy host; its JSON result and its stderr."""
    proc = subprocess.run([str(python), str(HOST), str(unzipped), str(steps), *params],
                          capture_output=True, text=True, env=env, timeout=300, check=False)
    assert proc.stdout.strip(), f"no result (exit {proc.returncode}): {proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def test_bundle_layout_and_requirements(bundled, bundled_dir):
    from fmu_src.builder import RUNTIME, interpreter

    req = (bundled_dir / "resources" / "requirements.txt").read_text().split()
    assert [r for r in req if "==" in r] == [f"{n}=={version(n)}" for n in RUNTIME]
    manifest = json.loads((bundled_dir / "resources" / "bundle.json").read_text())
    assert manifest == dict(interpreter(), packages={n: version(n) for n in RUNTIME})
    with zipfile.ZipFile(bundled) as z:
        names = z.namelist()
    assert "resources/site-packages/numba/__init__.py" in names
    assert "resources/pythonfmu/fmi2slave.py" in names, "pythonfmu's Python side (pythonfmu puts it there)"
    assert not [n for n in names if "/tests/" in n or "__pycache__" in n], "test suites or byte code bundled"


def test_self_contained_fmu_runs_with_particles_in_bare_hosts(bundled_dir, fmpy_python, md_bundled,
                                                             tmp_path):
    """fmpy in a venv with only fmpy, and the C host with no PYTHONPATH and a Python home
    without site-packages (so that everything but the standard library comes from the
    bundle): the same particle run, no message on stderr."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    res, err = run_host(fmpy_python, bundled_dir, STEPS, *PARTICLES, env=env)
    assert "error" not in res, err
    assert "MGSP.fmu" not in err, err
    assert res["dissipated_energy"] > 0.0 and res["max_contacts"] > 0, "particles dissipate and touch"

    exe = compile_c_host(tmp_path)
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    home = tmp_path / "home"
    (home / "lib" / stdlib.name).mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name not in ("site-packages", "dist-packages"):
            (home / "lib" / stdlib.name / entry.name).symlink_to(entry)
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    env.update(LD_PRELOAD=str(libpython), PYTHONHOME=str(home))
    vr = {v.name: v.valueReference for v in md_bundled.modelVariables}
    params = [f"r:{vr['fill_fraction']}=0.25", f"i:{vr['representative_cells']}=7"]
    proc = subprocess.run([str(exe), str(bundled_dir / "binaries" / "linux64" / "MGSP.so"),
                           (bundled_dir / "resources").as_uri(), md_bundled.guid,
                           f"{vr['base_z']},{vr['base_vz']},{vr['base_az']}", str(vr["payload_z"]),
                           "1e-4", str(STEPS), "2e-4", "60.0", *params],
                          capture_output=True, text=True, env=env, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "MGSP.fmu" not in proc.stderr, proc.stderr
    ys = np.array([float(line.split(",")[1]) for line in proc.stdout.split()])
    # the venv's numpy is the host's (fmpy needs it), the C host's the bundle's
    np.testing.assert_allclose(ys, res["payload_z"], rtol=1e-9, atol=1e-15,
                               err_msg="payload_z: C host against fmpy in the venv")


@pytest.fixture(scope="session")
def md_bundled(bundled_dir):
    return read_model_description(str(bundled_dir))


def test_missing_package_named_on_stderr_with_the_fix(plain_dir, fmpy_python):
    res, err = run_host(fmpy_python, plain_dir, 0)
    assert "error" in res, "the FMU started without numba"
    lines = [line for line in err.splitlines() if "MGSP.fmu cannot start" in line]
    assert len(lines) == 1, err
    assert "this Python has no scipy, numba, llvmlite, threadpoolctl" in lines[0]
    assert f"pip install -r {plain_dir / 'resources' / 'requirements.txt'}" in lines[0]
    assert "--self-contained" in lines[0]


def test_bundle_for_another_python_named(bundled_dir, fmpy_python, tmp_path):
    """The same bundle, its manifest claiming Python 3.99: the FMU does not use it and says why."""
    other = tmp_path / "other"
    (other / "resources").mkdir(parents=True)
    for entry in ("binaries", "modelDescription.xml"):
        (other / entry).symlink_to(bundled_dir / entry)
    for entry in (bundled_dir / "resources").iterdir():
        if entry.name not in ("bundle.json", "mgsp_isolator_fmu.py"):
            (other / "resources" / entry.name).symlink_to(entry)
    shutil.copy(bundled_dir / "resources" / "mgsp_isolator_fmu.py", other / "resources")
    manifest = json.loads((bundled_dir / "resources" / "bundle.json").read_text())
    (other / "resources" / "bundle.json").write_text(json.dumps(dict(manifest, python="3.99")))
    res, err = run_host(fmpy_python, other, 0)
    assert "error" in res
    here = f"{sys.version_info[0]}.{sys.version_info[1]}"
    suffix = f"({manifest['extension_suffix']} modules)"
    assert (f"its bundled packages are for cpython 3.99 on {manifest['platform']} {suffix}, this process "
            f"runs cpython {here} on {manifest['platform']} {suffix}") in err, err
    assert "Fix: run it in cpython 3.99" in err


def test_unwritable_cache_named_at_instantiation(plain_dir, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    env = dict(os.environ, MGSP_CACHE=str(blocker / "cache"))
    res, err = run_host(sys.executable, plain_dir, 0, env=env)
    assert res == {"instantiated": True}, err
    assert f"MGSP cache directory {blocker / 'cache'} is not writable" in err
    assert "Fix: set MGSP_CACHE to a writable directory" in err

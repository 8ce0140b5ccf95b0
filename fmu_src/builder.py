"""Builds the MGSP co-simulation FMU (``build(out_dir)`` writes out_dir/MGSP.fmu).

pythonfmu packs the slave (``fmu_src/mgsp_isolator_fmu.py``) with the installed
``mgsp_core`` in the FMU's resources; the model description is then completed: units on
every real variable and ``ModelStructure/InitialUnknowns`` (which pythonfmu leaves out), so
that ``fmpy.validation.validate_fmu`` finds no problem. Every FMU carries
``resources/requirements.txt`` (the run-time packages at the build environment's versions,
pythonfmu's ``deploy`` convention); a self-contained one also carries those packages, as
installed for the building interpreter, in ``resources/site-packages/`` and the
interpreter they were built for in ``resources/bundle.json`` (layout: ``docs/fmu.md``).
"""

from __future__ import annotations

import json
import shutil
import sys
import sysconfig
import tempfile
import zipfile
from importlib.metadata import distribution
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree as ET

from mgsp_core.interface import unit_of

SLAVE = Path(__file__).resolve().parent / "mgsp_isolator_fmu.py"
#: the slaves' base class, which keeps pythonfmu's wrapper from taking a host down, carried in
#: every FMU's resources
GUARD = SLAVE.with_name("mgsp_wrapper_guard.py")

#: distributions the FMU imports at run time, found by running it with particles in an
#: environment without them: numpy; scipy (modal reduction and packing, at initialisation);
#: numba and llvmlite (the kernels); threadpoolctl (modal reduction). Each one's import name
#: is its distribution name. pythonfmu's Python side is in every pythonfmu FMU already
#: (``resources/pythonfmu``, put there by pythonfmu's builder).
RUNTIME = ("numpy", "scipy", "numba", "llvmlite", "threadpoolctl")

#: parts of those distributions the FMU never imports: test suites, byte code and console
#: scripts (outside site-packages)
_NOT_BUNDLED = {"tests", "__pycache__", ".."}

#: unit name -> its SI base-unit exponents, for the model description's UnitDefinitions
_BASE_UNITS = {
    "m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}, "m/s2": {"m": "1", "s": "-2"},
    "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "rad/s2": {"rad": "1", "s": "-2"},
    "N": {"kg": "1", "m": "1", "s": "-2"}, "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "J": {"kg": "1", "m": "2", "s": "-2"}, "kg/m3": {"kg": "1", "m": "-3"},
    "Pa": {"kg": "1", "m": "-1", "s": "-2"}, "s": {"s": "1"}, "Hz": {"s": "-1"}, "1": {},
    "kg.m2": {"kg": "1", "m": "2"},
}


def complete_model_description(xml: bytes, unit_of=unit_of) -> bytes:
    """Add unit definitions, units (``unit_of(name)`` of each Real variable, default the MGSP
    FMU's) and ModelStructure/InitialUnknowns."""
    root = ET.fromstring(xml)
    variables = root.find("ModelVariables")
    used = set()
    for sv in variables:
        real = sv.find("Real")
        if real is not None:
            unit = unit_of(sv.get("name"))
            real.set("unit", unit)
            used.add(unit)
    units = ET.Element("UnitDefinitions")
    for u in sorted(used):
        el = ET.SubElement(units, "Unit", name=u)
        ET.SubElement(el, "BaseUnit", **_BASE_UNITS[u])
    root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
    structure = root.find("ModelStructure")
    init = structure.find("InitialUnknowns")
    if init is None:
        init = ET.SubElement(structure, "InitialUnknowns")
    for i, sv in enumerate(variables, start=1):
        if sv.get("causality") == "output":
            ET.SubElement(init, "Unknown", index=str(i), dependencies="")
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def requirements() -> str:
    """The run-time requirements at the build environment's versions (requirements.txt)."""
    pins = "".join(f"{name}=={distribution(name).version}\n" for name in RUNTIME)
    return "# what MGSP.fmu imports at run time (pythonfmu deploy -f MGSP.fmu installs it)\n" + pins


def interpreter() -> dict:
    """The interpreter a self-contained FMU's compiled packages are for."""
    return {"implementation": sys.implementation.name,
            "python": f"{sys.version_info[0]}.{sys.version_info[1]}", "platform": sysconfig.get_platform(),
            "extension_suffix": sysconfig.get_config_var("EXT_SUFFIX")}


def bundle_files():
    """(path inside site-packages, installed file) of every bundled file of :data:`RUNTIME`."""
    for name in RUNTIME:
        dist = distribution(name)
        for rel in dist.files:
            rel = PurePosixPath(rel.as_posix())
            if not _NOT_BUNDLED.intersection(rel.parts):
                yield rel, Path(dist.locate_file(rel))


def build(out_dir: Path, self_contained: bool = False) -> Path:
    """Build MGSP.fmu into out_dir and return its path; `self_contained` bundles the
    run-time packages of :data:`RUNTIME` for this interpreter and platform."""
    from pythonfmu.builder import FmuBuilder

    import mgsp_core

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp) / "mgsp_core"
        shutil.copytree(Path(mgsp_core.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
        raw = FmuBuilder.build_FMU(SLAVE, dest=Path(tmp) / "raw", project_files=[pkg, GUARD],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                   needsExecutionTool=False)
        target = out_dir / "MGSP.fmu"
        partial = target.with_suffix(".fmu.tmp")
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_model_description(data)
                dst.writestr(item.filename, data)
            dst.writestr("resources/requirements.txt", requirements())
            if self_contained:
                manifest = dict(interpreter(), packages={n: distribution(n).version for n in RUNTIME})
                dst.writestr("resources/bundle.json", json.dumps(manifest, indent=1) + "\n")
                for rel, path in bundle_files():  # deflate level 1: 122 MB in 6 s (level 6: 108 MB in 16 s)
                    dst.write(path, f"resources/site-packages/{rel}", compresslevel=1)
        partial.replace(target)
    return target

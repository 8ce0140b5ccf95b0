"""Builds the system example's other two FMUs: the shaker table and the shaker drive.

``build_table(out_dir, table)`` writes out_dir/ShakerTable.fmu with the table's modes
(:func:`mgsp_core.structure.table.table_modes`) in its resources; ``build_drive(out_dir)``
writes out_dir/ShakerDrive.fmu. Both need only numpy and pythonfmu's Python side at run
time. The model descriptions get units and ``ModelStructure/InitialUnknowns``, as
``MGSP.fmu``'s (:func:`fmu_src.builder.complete_model_description`).
"""

from __future__ import annotations

import json
import tempfile
import zipfile
from pathlib import Path

from fmu_src.builder import GUARD, complete_model_description
from mgsp_core.structure.table import ShakerTable, table_modes

__all__ = ["build_drive", "build_table"]

_HERE = Path(__file__).resolve().parent
TABLE_SLAVE = _HERE / "mgsp_shaker_table_fmu.py"
DRIVE_SLAVE = _HERE / "mgsp_shaker_drive_fmu.py"


def _table_unit(name: str) -> str:
    q = name.removeprefix("interface_").removeprefix("drive_")
    if q[0] in "fm" and len(q) == 2:
        return "N" if q[0] == "f" else "N.m"
    kind, axis = ("", q) if q in ("x", "y", "z", "rx", "ry", "rz") else (q[0], q[1:])
    return ("rad" if axis.startswith("r") else "m") + {"": "", "v": "/s", "a": "/s2"}[kind]


def _drive_unit(name: str) -> str:
    return {"frequency": "Hz", "ramp_time": "s"}.get(name, "N")


def _build(slave: Path, out_dir: Path, name: str, unit_of, project_files=()) -> Path:
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        raw = FmuBuilder.build_FMU(slave, dest=Path(tmp) / "raw", project_files=[GUARD, *project_files],
                                   needsExecutionTool=False)
        target = out_dir / f"{name}.fmu"
        partial = target.with_suffix(".fmu.tmp")
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_model_description(data, unit_of)
                dst.writestr(item.filename, data)
        partial.replace(target)
    return target


def build_table(out_dir: Path, table: ShakerTable | None = None) -> Path:
    """Build ShakerTable.fmu (the modes of `table`, default :class:`ShakerTable()`) into out_dir."""
    modes = table_modes(table if table is not None else ShakerTable())
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "table_modes.json"
        data.write_text(json.dumps(modes.to_dict()))
        return _build(TABLE_SLAVE, out_dir, "ShakerTable", _table_unit, [data])


def build_drive(out_dir: Path) -> Path:
    """Build ShakerDrive.fmu into out_dir."""
    return _build(DRIVE_SLAVE, out_dir, "ShakerDrive", _drive_unit)

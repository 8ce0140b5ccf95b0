"""The project's on-disk caches: one root, one source digest.

Every cache lives under :func:`root`, ``$MGSP_CACHE`` or else ``~/.cache/mgsp``:

* ``numba/<digest>/`` -- compiled kernels (numba's ``cache=True``), keyed by the digest of
  the whole ``mgsp_core`` package: numba does not notice when a cached kernel's callee in
  another module changes, so any change of the sources starts a fresh directory;
* ``packings/`` -- settled particle packings (:mod:`mgsp_core.particles.bed`);
* ``fmu/<digest>/`` -- the FMU's content-addressed copy of the ``mgsp_core`` it carries, so
  that numba's cache survives a master's temporary extraction;
* ``fmu-<digest>/MGSP.fmu`` -- FMUs built on demand by the harness.

Standard library only: the FMU slave loads this file before it can import the package.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ["root", "source_digest", "numba_dir", "configure_numba", "store"]

#: file types whose content makes a package's digest
_DIGESTED = (".py", ".toml")


def root() -> Path:
    """The cache root: ``$MGSP_CACHE``, else ``~/.cache/mgsp``."""
    env = os.environ.get("MGSP_CACHE")
    return Path(env) if env else Path(os.path.expanduser("~")) / ".cache" / "mgsp"


def source_digest(*package_dirs: Path | str) -> str:
    """SHA-256 (16 hex digits) of the .py and .toml files under the given package folders,
    by relative path and content (``__pycache__`` excluded)."""
    h = hashlib.sha256()
    for d in package_dirs:
        d = Path(d)
        h.update(d.name.encode() + b"\0")
        for f in sorted(d.rglob("*")):
            if f.is_file() and f.suffix in _DIGESTED and "__pycache__" not in f.parts:
                h.update(str(f.relative_to(d).as_posix()).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def numba_dir(package_dir: Path | str) -> Path:
    """Where numba caches the kernels of the package in `package_dir`."""
    return root() / "numba" / source_digest(package_dir)


def configure_numba(package_dir: Path | str) -> None:
    """Point numba's cache at :func:`numba_dir` unless ``$NUMBA_CACHE_DIR`` is set already."""
    import sys

    if "NUMBA_CACHE_DIR" in os.environ:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(numba_dir(package_dir))
    numba = sys.modules.get("numba")
    if numba is not None:  # imported by the host already: its configuration was read
        numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]


def store(path: Path, write) -> None:
    """Write a cache file atomically: ``write(tmp)`` into a temporary beside `path`, then rename.
    An unwritable cache is no error (the value is computed again next time)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp{path.suffix}")
        write(tmp)
        tmp.replace(path)
    except OSError:
        pass

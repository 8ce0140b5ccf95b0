"""The project's on-disk caches: one root, one source digest.

Every cache lives under :func:`root`, ``$MGSP_CACHE`` or else ``~/.cache/mgsp``:

* ``numba/<digest>/`` -- compiled kernels (numba's ``cache=True``), keyed by the digest of
  the whole ``mgsp_core`` package: numba does not notice when a cached kernel's callee in
  another module changes, so any change of the sources starts a fresh directory; inside it
  by folder within the package, so that every copy of the same sources shares them;
* ``packings/`` -- settled particle packings (:mod:`mgsp_core.particles.bed`);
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
    """Point numba's cache at :func:`numba_dir` unless ``$NUMBA_CACHE_DIR`` is set already; where
    it is this package's :func:`numba_dir`, key its kernels by their place in the package
    rather than by absolute path (:func:`_share_copies`). Call before the kernels are defined."""
    import sys

    own = str(numba_dir(package_dir))
    os.environ.setdefault("NUMBA_CACHE_DIR", own)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported by the host already: its configuration was read
        numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
    if os.environ["NUMBA_CACHE_DIR"] == own:
        _share_copies(Path(package_dir).resolve(), own)


def _share_copies(package_dir: Path, cache_dir: str) -> None:
    """Cache the kernels of the package in `package_dir` under `cache_dir` by their folder
    inside the package and their file's content, not by absolute path and modification time
    as numba does: every copy of the same sources (a checkout, an installed package, an FMU
    extracted to a temporary folder) then compiles once. `cache_dir` is keyed by the whole
    package's digest, so a changed callee in another module cannot reuse a stale caller."""
    from numba.core import caching

    class PackageLocator(caching.UserProvidedCacheLocator):
        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            rel = Path(py_file).resolve().parent.relative_to(package_dir)
            self._cache_path = os.path.join(cache_dir, "_".join((package_dir.name, *rel.parts)))

        def get_source_stamp(self):
            with open(self._py_file, "rb") as f:
                return hashlib.sha256(f.read()).hexdigest()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not Path(py_file).resolve().is_relative_to(package_dir):
                return None
            return super().from_function(py_func, py_file)

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)  # _CacheImpl in older numba
    if impl is None:  # keyed by absolute path, as numba does
        return
    locators = impl._locator_classes
    locators[:] = [c for c in locators if c.__name__ != PackageLocator.__name__]
    locators.insert(0, PackageLocator)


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

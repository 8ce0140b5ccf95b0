"""One cache root for every cache, and one source digest."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from mgsp_core import cache


def test_root_honours_mgsp_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("MGSP_CACHE", str(tmp_path))
    assert cache.root() == tmp_path
    assert cache.numba_dir(Path(cache.__file__).parent).parent == tmp_path / "numba"
    monkeypatch.delenv("MGSP_CACHE")
    assert cache.root() == Path(os.path.expanduser("~")) / ".cache" / "mgsp"


def test_packings_and_fmus_live_under_the_root(monkeypatch, tmp_path):
    from harness.master import source_digest
    from mgsp_core.particles.bed import _pack_cache_file

    monkeypatch.setenv("MGSP_CACHE", str(tmp_path))
    assert _pack_cache_file(("key",)).parent == tmp_path / "packings"
    assert len(source_digest()) == 16


def test_numba_cache_follows_mgsp_cache_in_a_fresh_process(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["MGSP_CACHE"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", "import os, mgsp_core; print(os.environ['NUMBA_CACHE_DIR'])"],
                         capture_output=True, text=True, check=True, env=env)
    assert Path(out.stdout.strip()).parent == tmp_path / "numba"


def test_copies_of_the_package_share_their_compiled_kernels(tmp_path):
    """Two copies of mgsp_core at different paths and modification times (a checkout and an
    FMU's temporary extraction): what the first compiles the second loads, in the digest's
    numba folder, and an edited copy (another digest) compiles on its own."""
    script = ("import mgsp_core.particles.kernels as dk; dk._cross(1.0, 0.0, 0.0, 0.0, 1.0, 0.0); "
              "print(sum(dk._cross.stats.cache_hits.values()), sum(dk._cross.stats.cache_misses.values()))")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["MGSP_CACHE"] = str(tmp_path / "cache")
    copies = []
    for k in range(3):
        copies.append(tmp_path / f"copy{k}")
        shutil.copytree(Path(cache.__file__).parent, copies[-1] / "mgsp_core", ignore=shutil.ignore_patterns("__pycache__"))
    for f in (copies[1] / "mgsp_core").rglob("*.py"):
        os.utime(f, (1e9, 1e9))
    (copies[2] / "mgsp_core" / "config.py").write_text((copies[2] / "mgsp_core" / "config.py").read_text() + "\n# edited\n")

    def hits_misses(copy):
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, env=env,
                             cwd=copy)
        return tuple(int(n) for n in out.stdout.split()[:2])

    first, second, edited = (hits_misses(c) for c in copies)
    assert first == (0, 1), f"the first copy compiles: {first}"
    assert second == (1, 0), f"the second copy loads the first one's kernel: {second}"
    assert edited == (0, 1), f"an edited copy compiles its own: {edited}"
    assert len(list((tmp_path / "cache" / "numba").iterdir())) == 2


def test_digest_follows_content_and_names_of_every_source(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(Path(cache.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    d0 = cache.source_digest(pkg)
    (pkg / "__pycache__").mkdir(exist_ok=True)
    (pkg / "__pycache__" / "x.py").write_text("ignored")
    assert cache.source_digest(pkg) == d0
    kernels = next(pkg.rglob("kernels.py"))
    kernels.rename(kernels.with_name("renamed.py"))  # a renamed kernel file cannot drop out
    d1 = cache.source_digest(pkg)
    assert d1 != d0
    f = pkg / "config.py"
    f.write_text(f.read_text() + "\n# changed\n")
    assert cache.source_digest(pkg) not in (d0, d1)


def test_restitution_calibration_is_kept_exactly_on_disk(monkeypatch, tmp_path):
    """The damping calibration (seconds of ODE solves) is read back bit for bit, and a
    damaged file is calibrated again."""
    from mgsp_core.particles import bed

    monkeypatch.setenv("MGSP_CACHE", str(tmp_path))
    bed.damping_beta.cache_clear()
    try:
        beta = bed.damping_beta(0.55)
        (path,) = (tmp_path / "restitution").glob("beta-*.txt")
        bed.damping_beta.cache_clear()
        assert bed.damping_beta(0.55) == beta  # from the file
        path.write_text("garbage")
        bed.damping_beta.cache_clear()
        assert bed.damping_beta(0.55) == beta  # calibrated again
        assert float.fromhex(path.read_text()) == beta
    finally:
        bed.damping_beta.cache_clear()

"""Build the MGSP co-simulation FMU: ``python build.py [--out DIR] [--self-contained]`` writes
DIR/MGSP.fmu (default dist/).

The default FMU (under a megabyte) runs in any host Python that has its requirements
(``resources/requirements.txt``); ``--self-contained`` also bundles them (122 MB), for
this interpreter's Python version and platform only (see docs/fmu.md).
"""

import argparse
from pathlib import Path

from fmu_src.builder import build


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "dist"), help="output directory")
    p.add_argument("--self-contained", action="store_true",
                   help="bundle numpy, scipy, numba, llvmlite and threadpoolctl for this interpreter, "
                        "so that a host needs only a compatible libpython")
    args = p.parse_args(argv)
    print(f"wrote {build(Path(args.out), self_contained=args.self_contained)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

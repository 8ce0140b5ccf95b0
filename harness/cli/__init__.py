"""The ``mgsp`` command line: a small front end over the library's functions.

One module per subcommand (:mod:`~harness.cli.design`, :mod:`~harness.cli.linear_frf`,
:mod:`~harness.cli.cell`, :mod:`~harness.cli.sweep`, :mod:`~harness.cli.convergence`,
:mod:`~harness.cli.system`),
each registering its options with ``add_parser`` and running with ``run(args)``; the
work is done by library functions, the modules only parse, call and print. Every input
error (:class:`mgsp_core.validation.InputError`) becomes one line on stderr and exit
status 2, never a traceback. A SIGTERM ends a command as Ctrl-C does, through its cleanup
(a sweep terminates its worker processes), with exit status 143.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from harness.cli import cell, convergence, design, linear_frf, sweep, system
from mgsp_core.validation import InputError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mgsp", description="MGSP: a particle-damped vibration "
                                "isolator (FE + DEM), its co-simulation FMU and FRF harness")
    sub = p.add_subparsers(dest="command", required=True)
    for command in (design, linear_frf, cell, sweep, convergence, system):
        command.add_parser(sub)
    return p


def _terminated(signum, frame):
    """SIGTERM as an exception, so that the command's cleanup runs."""
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()  # only it may set handlers
    previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
    try:
        return args.func(args)
    except InputError as exc:
        print(f"mgsp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)

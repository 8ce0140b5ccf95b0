"""What the project's pythonfmu slaves make up for in pythonfmu's native wrapper (0.7.0,
``PySlaveInstance.cpp``), so that an FMU never takes its host down.

A refused call. The wrapper turns a Python exception in a slave method into fmi2Fatal and,
on the way, releases its references to the slave's class, instance and log queue without
forgetting them; fmi2FreeInstance then releases them again, one release more than the
wrapper owns. A master that frees an instance after a refused call (as a master should) thus
frees live objects: measured with fmpy, the second refused initialisation followed by
fmi2FreeInstance ends the host (a segmentation fault, or glibc's "corrupted double-linked
list"); fmi2Reset after a refused call releases the instance and its log queue a second time
as well (read in the wrapper's source, not measured). :func:`refuse` gives the wrapper, before
raising, the reference it will release once too often, so that a refused instance can be
freed, or left, safely; a refused instance that is never freed stays in memory until the host
exits. A slave derived from :class:`RefusingSlave` refuses so whatever goes wrong in a method
the wrapper calls (a setter given a variable of another type, a state it cannot set, an error
of its own).

The host's exit. The wrapper keeps the state of its Python use in a static ``shared_ptr``
that a function run when the library is unloaded resets. A host process that exits with the
library still loaded (an instance never freed, or a master that keeps it) destroys the static
first and then resets it, a second release of freed memory: glibc's "corrupted double-linked
list" at exit, measured in 3 of 24 exits of a Python host that kept three refused instances,
and the abort after every test had passed in CI. So, in a Python host, this module resets it
itself at the interpreter's exit (``finalizePythonInterpreter``, which the wrapper exports)
in every copy of the binary this process made an instance from that is still loaded (0 of 24
exits failed); the reset then leaves nothing to release twice. A non-Python host, where the
wrapper's own thread ends the interpreter, is left as it is.

The module name is unique to this project's FMUs (pythonfmu slaves share the host's
interpreter); each of them carries it in its resources.
"""

import atexit
import ctypes
import functools
import os
import sys
import threading
from pathlib import Path
from typing import NoReturn

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

#: the slave methods pythonfmu's wrapper calls on an instance (``PySlaveInstance.cpp``)
WRAPPER_CALLS = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step",
                 "terminate", "get_real", "get_integer", "get_boolean", "get_string", "set_real", "set_integer",
                 "set_boolean", "set_string", "_get_fmu_state", "_set_fmu_state")


class Refused(RuntimeError):
    """A slave refused an FMI call; its message names the field, its value and what is allowed."""


def refuse(slave, message: str) -> NoReturn:
    """Log `message` as an error through the FMI logger and raise :class:`Refused`, having
    first given the wrapper the reference it releases once too often (module docstring)."""
    slave.log(message, Fmi2Status.error)
    for obj in (slave, type(slave), slave._get_log_queue()):  # the wrapper's pInstance_, pClass_, pMessages_
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
    raise Refused(message)


def _refusing(method, name):
    """`method` of a slave, an exception in it refused (:func:`refuse`) with `name` and its text."""
    @functools.wraps(method)
    def call(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except Refused:
            raise
        except Exception as exc:  # noqa: BLE001 (whatever it is, the host must not go down)
            refuse(self, f"{name} refused: {type(exc).__name__}: {exc}")

    call.refuses = True
    return call


#: the wrapper binaries this process made slave instances from (module text)
_BINARIES: set = set()


def _reset_wrappers() -> None:
    """At the interpreter's exit in a Python host (its main thread is the process's), reset
    the wrapper's static state in every binary of :data:`_BINARIES` still loaded."""
    if not sys.platform.startswith("linux") or threading.get_native_id() != os.getpid():
        return
    for path in sorted(_BINARIES):
        try:
            library = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:  # unloaded already: its own unload has reset it
            continue
        library.finalizePythonInterpreter()


atexit.register(_reset_wrappers)


class RefusingSlave(Fmi2Slave):
    """An Fmi2Slave whose every method in :data:`WRAPPER_CALLS`, defined or inherited by a
    subclass, refuses (:func:`refuse`) instead of letting an exception through, and whose
    instances note the wrapper binary they were made from (:data:`_BINARIES`)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.resources:
            _BINARIES.update(str(b) for b in (Path(self.resources).parent / "binaries").glob("*/*.so"))

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for name in WRAPPER_CALLS:
            method = getattr(cls, name)
            if not getattr(method, "refuses", False):
                setattr(cls, name, _refusing(method, name))

"""Refusing an FMI call from a pythonfmu slave without taking the host down.

pythonfmu's native wrapper (0.7.0, ``PySlaveInstance.cpp``) turns a Python exception in a
slave method into fmi2Fatal and, on the way, releases its references to the slave's class,
instance and log queue without forgetting them; fmi2FreeInstance then releases them again,
one release more than the wrapper owns. A master that frees an instance after a refused call
(as a master should) thus frees live objects: measured with fmpy, the second refused
initialisation followed by fmi2FreeInstance ends the host (a segmentation fault, or glibc's
"corrupted double-linked list"); fmi2Reset after a refused call releases the instance and its
log queue a second time as well (read in the wrapper's source, not measured).
:func:`refuse` gives the wrapper, before raising, the reference it will release once too
often, so that a refused instance can be freed, or left, safely; a refused instance that is
never freed stays in memory until the host exits.

The module name is unique to this project's FMUs (pythonfmu slaves share the host's
interpreter); each of them carries it in its resources.
"""

import ctypes
from typing import NoReturn

from pythonfmu.enums import Fmi2Status


class Refused(RuntimeError):
    """A slave refused an FMI call; its message names the field, its value and what is allowed."""


def refuse(slave, message: str) -> NoReturn:
    """Log `message` as an error through the FMI logger and raise :class:`Refused`, having
    first given the wrapper the reference it releases once too often (module docstring)."""
    slave.log(message, Fmi2Status.error)
    for obj in (slave, type(slave), slave._get_log_queue()):  # the wrapper's pInstance_, pClass_, pMessages_
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
    raise Refused(message)

"""Serial or parallel stepping of a bed's cells, chosen by timing both while the simulator runs.

The DEM steps a bed's cells in one parallel region per DEM step (a few microseconds of
simulated time, about 150 us of work at the FMU's defaults). On quiet cores two threads take
0.79 of one thread's wall time there; on cores that other work shares, the region waits for
whichever thread the scheduler parked, and two threads took 2.9 times one thread's time
(``docs/studies/speed-levers.md``). Which holds depends on the host at the moment, so the
simulator measures it: every :data:`CYCLE_STEPS` communication steps it times
:data:`PROBE_STEPS` of them in each mode and runs the rest in the faster one. Serial and
parallel stepping give bitwise the same result, so the choice changes the speed only.
"""

from __future__ import annotations

import statistics

from mgsp_core.particles import kernels as dk

#: communication steps timed in each mode per probe
PROBE_STEPS = 8
#: communication steps per cycle: a probe of both modes, then the faster one for the rest
#: (a probe of the slower mode costs under 1 % of a cycle where it is three times slower)
CYCLE_STEPS = 1000


class ThreadChoice:
    """Sets ``prm[P_THREADS]`` of a bed before each communication step and learns from its
    wall time which mode is faster.

    Parameters
    ----------
    prm : ndarray, (N_PRM,)
        The bed's parameter vector; ``prm[P_THREADS]`` holds the threads it may use.
    """

    def __init__(self, prm):
        self._prm = prm
        self._threads = float(prm[dk.P_THREADS])
        self._step = 0
        self._times: tuple[list[float], list[float]] = ([], [])  # parallel, serial [s]
        self.parallel = True  #: the mode of the last (or the current) communication step
        self.steps = [0, 0]  #: communication steps run [parallel, serial]

    def before_step(self) -> None:
        """Choose the mode of the next communication step."""
        k = self._step % CYCLE_STEPS
        if k < 2 * PROBE_STEPS:
            self.parallel = k < PROBE_STEPS
        elif k == 2 * PROBE_STEPS:
            par, ser = self._times
            self.parallel = statistics.median(par) <= statistics.median(ser)
            par.clear()
            ser.clear()
        self._prm[dk.P_THREADS] = self._threads if self.parallel else 1.0

    def after_step(self, wall_s: float) -> None:
        """Record the wall time [s] of the communication step just run."""
        if self._step % CYCLE_STEPS < 2 * PROBE_STEPS:
            self._times[0 if self.parallel else 1].append(wall_s)
        self.steps[0 if self.parallel else 1] += 1
        self._step += 1


def thread_choice(bed) -> ThreadChoice | None:
    """A :class:`ThreadChoice` for a :class:`~mgsp_core.particles.bed.ParticleBed` that the
    DEM would step in parallel (see ``kernels._parallel``), else None."""
    if bed.n_cells > 1 and bed.n_particles >= dk.PARALLEL_MIN_PARTICLES and bed.prm[dk.P_THREADS] > 1.0:
        return ThreadChoice(bed.prm)
    return None

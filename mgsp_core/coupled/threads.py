"""Serial or parallel stepping of a bed's cells, chosen by timing both while the simulator runs.

The DEM steps a bed's cells in one parallel region per DEM step (a few microseconds of
simulated time). On quiet cores two threads took 0.52-0.73 of one thread's wall time there,
on beds of 210 to 1463 particles (docs/studies/speed-levers.md, ninth session); on cores
that other work shares, the region waits for whichever thread the scheduler parked, and two
threads took 2 to 33 times one thread's time (eighth session). Which holds depends on the
host at the moment, so the simulator measures it, for every bed of more than one cell
whatever its size: every :data:`CYCLE_STEPS` communication steps it times
:data:`PROBE_STEPS` of them serially, then up to as many in parallel, and runs the rest of
the cycle in parallel only if those took less than :data:`PARALLEL_GAIN` of the serial
steps' time. A parallel probe ends as soon as it has taken that long, so that where parallel
stepping is many times slower a probe costs no more than the serial steps' time (under 1 %
of a cycle). Serial and parallel stepping give bitwise the same result, so the choice changes
the speed only.
"""

from __future__ import annotations

import numba

from mgsp_core.particles import kernels as dk

#: communication steps timed in each mode per probe
PROBE_STEPS = 8
#: communication steps per cycle: a probe, then the faster mode for the rest
CYCLE_STEPS = 1000
#: parallel stepping is kept for a cycle only if its probe took less than this fraction of the
#: serial probe's time [-]. On quiet cores it took 0.52-0.73 on beds of 210-1463 particles;
#: a probe that another process's work disturbed (two cases probing at once) was seen to pick
#: it at parity and slow both (docs/studies/speed-levers.md, ninth session)
PARALLEL_GAIN = 0.8


class ThreadChoice:
    """Sets ``prm[P_THREADS]`` of a bed before each communication step and learns from its
    wall time which mode is faster.

    Parameters
    ----------
    prm : ndarray, (N_PRM,)
        The bed's parameter vector; ``prm[P_THREADS]`` is set to 1 or `threads` per step.
    threads : int
        Threads of the parallel mode (> 1).
    """

    def __init__(self, prm, threads: int):
        self._prm = prm
        self._threads = float(threads)
        self._step = 0
        self._serial_s = 0.0  # wall time of this cycle's serial probe [s]
        self._parallel_s = 0.0  # and of its parallel probe so far [s]
        self._lost = False  # the parallel probe of this cycle has taken PARALLEL_GAIN x the serial
        self.parallel = False  #: the mode of the last (or the current) communication step
        self.steps = [0, 0]  #: communication steps run [parallel, serial]

    def before_step(self) -> None:
        """Choose the mode of the next communication step."""
        k = self._step % CYCLE_STEPS
        if k == 0:
            self._serial_s = self._parallel_s = 0.0
            self._lost = False
        self.parallel = k >= PROBE_STEPS and not self._lost
        self._prm[dk.P_THREADS] = self._threads if self.parallel else 1.0

    def after_step(self, wall_s: float) -> None:
        """Record the wall time [s] of the communication step just run."""
        k = self._step % CYCLE_STEPS
        if k < PROBE_STEPS:
            self._serial_s += wall_s
        elif k < 2 * PROBE_STEPS and self.parallel:
            self._parallel_s += wall_s
            self._lost = self._parallel_s >= PARALLEL_GAIN * self._serial_s
        self.steps[0 if self.parallel else 1] += 1
        self._step += 1


def thread_choice(bed) -> ThreadChoice | None:
    """A :class:`ThreadChoice` for a :class:`~mgsp_core.particles.bed.ParticleBed` of more than
    one cell with particles, when the caller runs more than one numba thread; else None (the
    bed keeps the mode ``build_bed`` gave it)."""
    threads = numba.get_num_threads()
    if bed.n_cells > 1 and bed.n_particles > 0 and threads > 1:
        return ThreadChoice(bed.prm, threads)
    return None

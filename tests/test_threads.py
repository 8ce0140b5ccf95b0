"""The choice between serial and parallel stepping of a bed's cells: it follows the faster
mode, re-probes every cycle and leaves the result bitwise unchanged."""

import dataclasses

import numba
import numpy as np
import pytest
from conftest import shake

from mgsp_core.coupled import threads
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.coupled.threads import thread_choice
from mgsp_core.particles import kernels as dk
from mgsp_core.particles.bed import PARALLEL_MIN_PARTICLES, patch_bed


def run_cycle(choice, parallel_s, serial_s, n):
    """n communication steps taking parallel_s or serial_s [s]; the modes run."""
    modes = []
    for _ in range(n):
        choice.before_step()
        modes.append(choice.parallel)
        choice.after_step(parallel_s if choice.parallel else serial_s)
    return modes


@pytest.mark.parametrize("parallel_s,serial_s,probed,held", [(0.7, 1.0, 8, True), (0.85, 1.0, 8, False),
                                                             (2.9, 1.0, 3, False), (40.0, 1.0, 1, False)])
def test_the_faster_mode_is_held_until_the_next_probe(parallel_s, serial_s, probed, held):
    """A probe times PROBE_STEPS serial steps, then parallel ones until they have taken
    PARALLEL_GAIN (0.8) of the serial steps' time in all (6.4 s here: reached at the 8th step
    at 0.85 s a step, the 3rd at 2.9 s, the 1st at 40 s; not at 0.7 s), and the cycle runs on
    in parallel only if they did not."""
    assert threads.PARALLEL_GAIN == 0.8
    prm = np.zeros(dk.N_PRM)
    choice = threads.ThreadChoice(prm, 2)
    p, cycle = threads.PROBE_STEPS, threads.CYCLE_STEPS
    modes = run_cycle(choice, parallel_s, serial_s, cycle + 2 * p + 1)
    assert modes[:p + probed] == [False] * p + [True] * probed
    assert set(modes[p + probed:cycle]) == {held}
    assert modes[cycle:cycle + p + 1] == [False] * p + [True]  # probed again
    assert prm[dk.P_THREADS] == (2.0 if modes[-1] else 1.0)  # the mode set for the last step
    assert choice.steps == [modes.count(True), modes.count(False)]


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_a_bed_gets_a_choice_with_threads_and_cells_to_share(design, reduced):
    """With two threads a small bed (7 cells at 25 % fill, under the threshold of a bed stepped
    without timing) gets a choice, which starts each cycle serially and probes parallel
    stepping; with one thread, or one cell, none (the bed then stays serial)."""
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.25, representative_cells=7))
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(2)
        small = CoupledSimulator(d, reduced)
        numba.set_num_threads(1)
        single = CoupledSimulator(d, reduced)
    finally:
        numba.set_num_threads(before)
    assert small.bed.n_particles < PARALLEL_MIN_PARTICLES and small.bed.prm[dk.P_THREADS] == 1
    assert small.threads is not None and single.threads is None
    shake(small, threads.PROBE_STEPS + 1, amp=3e-4, f_hz=60.0)
    assert small.threads.steps == [1, threads.PROBE_STEPS] and small.bed.prm[dk.P_THREADS] == 2
    one = patch_bed(design, 1, 0.25)
    assert thread_choice(one) is None


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_switching_modes_leaves_the_result_bitwise_unchanged(design, reduced):
    """The FMU's default bed (19 cells at 93 % fill), switched between parallel and serial
    stepping every third communication step, against the same bed stepped serially throughout;
    the simulator consults its choice at every step."""
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.93, representative_cells=19))
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        switched = CoupledSimulator(d, reduced)
        serial = CoupledSimulator(d, reduced)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(switched.q_eq, serial.q_eq)  # the settling does not depend on it
    assert dk._parallel(switched.bed.arrays, switched.bed.prm) and switched.threads is not None
    n = 12
    chosen = shake(switched, n, amp=3e-4, f_hz=60.0)  # about 4 g at the cells: awake
    assert sum(switched.threads.steps) == n
    switched.threads = serial.threads = None
    serial.bed.prm[dk.P_THREADS] = 1.0
    a = []
    for k in range(n):
        switched.bed.prm[dk.P_THREADS] = 2.0 if k % 6 < 3 else 1.0
        a.append(shake(switched, 1, amp=3e-4, f_hz=60.0))
    b = shake(serial, 2 * n, amp=3e-4, f_hz=60.0)
    assert np.abs(b[:, 2]).max() > 0.0
    np.testing.assert_array_equal(np.vstack([chosen] + a), b)

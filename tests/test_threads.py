"""The choice between serial and parallel stepping of a bed's cells: it follows the faster
mode, re-probes every cycle and leaves the result bitwise unchanged."""

import dataclasses

import numba
import numpy as np
import pytest
from conftest import shake

from mgsp_core.coupled import threads
from mgsp_core.coupled.simulator import CoupledSimulator
from mgsp_core.particles import kernels as dk


def run_cycle(choice, parallel_s, serial_s, n):
    """n communication steps taking parallel_s or serial_s [s]; the modes run."""
    modes = []
    for _ in range(n):
        choice.before_step()
        modes.append(choice.parallel)
        choice.after_step(parallel_s if choice.parallel else serial_s)
    return modes


@pytest.mark.parametrize("parallel_s,serial_s,held", [(1.0, 2.9, True), (2.9, 1.0, False)])
def test_the_faster_mode_is_held_until_the_next_probe(parallel_s, serial_s, held):
    prm = np.zeros(dk.N_PRM)
    prm[dk.P_THREADS] = 2.0
    choice = threads.ThreadChoice(prm)
    p = threads.PROBE_STEPS
    modes = run_cycle(choice, parallel_s, serial_s, threads.CYCLE_STEPS + 2 * p + 1)
    assert modes[:2 * p] == [True] * p + [False] * p
    assert set(modes[2 * p:threads.CYCLE_STEPS]) == {held}
    assert modes[threads.CYCLE_STEPS:threads.CYCLE_STEPS + 2 * p] == [True] * p + [False] * p  # probed again
    assert prm[dk.P_THREADS] == (2.0 if held else 1.0)
    assert choice.steps == [modes.count(True), modes.count(False)]


def test_a_bed_that_is_stepped_serially_gets_no_choice(design, reduced):
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.25, representative_cells=7))
    assert CoupledSimulator(d, reduced).threads is None  # under PARALLEL_MIN_PARTICLES


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_switching_modes_leaves_the_result_bitwise_unchanged(design, reduced):
    """The FMU's default bed (19 cells at 93 % fill) through both probes and into the held mode,
    against the same bed stepped serially throughout."""
    d = dataclasses.replace(design, particles=dataclasses.replace(
        design.particles, fill_fraction=0.93, representative_cells=19))
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        chosen = CoupledSimulator(d, reduced)
        serial = CoupledSimulator(d, reduced)
    finally:
        numba.set_num_threads(before)
    assert chosen.bed.n_particles >= dk.PARALLEL_MIN_PARTICLES and chosen.threads is not None
    serial.threads = None
    serial.bed.prm[dk.P_THREADS] = 1.0
    n = 2 * threads.PROBE_STEPS + 4
    a = shake(chosen, n, amp=3e-4, f_hz=60.0)  # about 4 g at the cells: awake
    b = shake(serial, n, amp=3e-4, f_hz=60.0)
    assert chosen.threads.steps[0] >= threads.PROBE_STEPS and chosen.threads.steps[1] >= threads.PROBE_STEPS
    assert np.abs(a[:, 2]).max() > 0.0
    np.testing.assert_array_equal(a, b)

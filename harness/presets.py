"""Sweep settings: the ``quick`` and ``paper`` presets, TOML and command-line overrides.

A :class:`SweepSettings` holds everything that defines a fill-fraction sweep: the grid
(fill fractions x input axes x any other FMU parameter), the excitation (the paper's
linear swept sine, Eq. 7, with a short C2 taper and a ring-down tail), the communication
step, the FRF estimator settings and the FMU parameters held fixed. Presets are instances;
overrides come from a TOML file (same field names, ``[parameters]`` and ``[grid]`` tables)
and from ``name=value`` pairs, and are validated in :meth:`SweepSettings.validated`.

Rotational inputs are a pure rotation of the base about its centre (the other five base
DOFs held at zero); the paper instead left the base's Z translation free for its thetaX
input.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field

import numpy as np

from harness.case_design import (
    ALIKE_BOUND,
    ALIKE_DAMPING,
    ALIKE_FREQUENCIES_HZ,
    auto_dem_time_step,
    fmu_design,
    jammed,
    locked_bed_model,
    monolayer,
    moves_alike,
    rolling_bed_model,
    simulated_cells,
)
from harness.stepped import ESTIMATE_LINES, LINE_SEPARATION_CYCLES
from mgsp_core.config import STANDARD_GRAVITY_M_S2, check_cell_count
from mgsp_core.interface import AXES, CONFIG_FILE, PARAMETERS
from mgsp_core.validation import (
    InputError,
    check_choice,
    check_integer,
    check_non_negative,
    check_positive,
    check_range,
    fail,
)

#: FMU parameters a sweep may set or grid over (name -> type): the FMU's own, less the fill
#: fraction (a sweep dimension of its own)
FMU_PARAMETERS = {**{p.name: p.kind for p in PARAMETERS.values() if p.name != "fill_fraction"},
                  CONFIG_FILE: str}
#: the outputs the paper shows for an input: translations for a translation, rotations for a rotation
PAPER_OUTPUTS = {"x": ("x", "y", "z"), "y": ("x", "y", "z"), "z": ("x", "y", "z"),
                 "rx": ("rx", "ry", "rz"), "ry": ("rx", "ry", "rz"), "rz": ("rx", "ry", "rz")}


#: FRF estimators of a swept sine (see SweepSettings.estimator)
ESTIMATORS = ("tfestimate", "full-record")
#: excitations (see SweepSettings.excitation)
EXCITATIONS = ("swept", "stepped")
#: orders in which a stepped sine runs its steps (see SweepSettings.direction)
DIRECTIONS = ("up", "down")
#: how excitation levels are given (see SweepSettings.levels)
LEVEL_KINDS = ("displacement", "acceleration")
#: step frequencies of the paper preset [Hz]: 5-300 Hz, every 0.5 Hz over the suspension modes;
#: outside the suspension band each on the isolation's smooth background: at least
#: LINE_SEPARATION_CYCLES / measure_s (5 Hz) from every mode of the structure, so that a glide's
#: ringing is a line its windows fit, and where a 1 % shift of frequency moves no direct |H| of
#: the structure by more than 10 % (within 1.08 here), so that a step's value does not hang on
#: the structure's exact frequencies. Until the twenty-sixth session the preset stepped at 100
#: and 220 Hz instead of 110 and 180 Hz: 100 Hz lay 0.6 Hz above the legs' six modes at
#: 99.1-99.4 Hz, on a flank that falls tenfold from 99.5 to 100 Hz (a 1 % shift: 18.7 times),
#: 220 Hz on X's and Y's antiresonance after the legs' second cluster at 209.5-210.3 Hz and on
#: Z's flank beside its own at 217.5 Hz (13.9 times); X/X on the locked bed at 100 Hz 0.043,
#: 0.037, 0.029 at 25, 50, 93 % fill (at 110 Hz 0.077, 0.071, 0.063), at 220 Hz 0.00057-0.00032
#: (at 180 Hz 0.036-0.030). The 100 Hz step's neighbouring modes, 0.07 cycles per 0.1 s window
#: away, kept it simulated 5-5.7 s wherever the cells were awake there (X at 50 % fill: 5.70 s
#: and 121 s of CPU after 75 Hz, against 0.60 s and 27 s at 110 Hz), and X at 25 % fill's 220 Hz
#: dwelt 3.2-3.7 s on its antiresonance's noise (docs/studies/speed-levers.md, twenty-sixth session)
PAPER_STEPS_HZ = (5.0, 10.0, 15.0, 20.0, 23.0, *(25.0 + 0.5 * k for k in range(14)), 33.0, 36.0, 42.0,
                  55.0, 75.0, 110.0, 150.0, 180.0, 300.0)
#: the presets' convergence criterion: each fidelity change (and, read beside it, another
#: packing of the particles) moves every peak with particles by less than this [-]
PEAK_BOUND = 0.05
#: peaks of an exact (linear, zero-fill) case are located to this [Hz] when peaks are refined:
#: it costs nothing, and the undamped peak is about 0.05 Hz wide at half power
EXACT_RESOLUTION_HZ = 1e-3
#: C2 start ramp of a stepped sine and the fewest settle and measure cycles of a step
STEP_RAMP_CYCLES, STEP_MIN_CYCLES = 2, 3
#: a stepped sine's run whose first step lies within the windows' line separation,
#: ``LINE_SEPARATION_CYCLES / measure_s`` (5 Hz), of a suspension mode that its input drives
#: (:meth:`SweepSettings.driven_modes`: a modal residue of at least DRIVEN_MODE_SHARE of the
#: largest in the judged outputs) starts over RAMP_BEATS beats against the nearest such mode
#: (whole cycles, at most half of ``max_dwell_s``), not STEP_RAMP_CYCLES: a start from rest
#: that near rings the modes at the structure's damping (1/600: 0.31 /s at 30 Hz, 3 s)
#: beside a line its windows cannot separate. The simulator from rest at thetaX at 25 %
#: fill's 28 Hz read its first windows 75 % off after 2 cycles, 0.21 % after 5 beats
#: (2.86 s). Whole cases, seed 0, against the same without the ramp: thetaX at 25 % fill 40.4 s
#: simulated against 42.2 s, thetaZ 30.1 against 33.6 s, thetaX at 93 % 74.5 against 82.1 s
#: (its 25 Hz settled, within 0.04 % of the locked bed, where it had not in 8 s), thetaX and
#: thetaZ at 50 %, whose loose beds damp the ringing, 1.4 and 1.2 s more; every peak within
#: 1.1 %, inside the packings' spread over three seeds (2.7 % and 2.2 % at 25 %; docs/
#: studies/speed-levers.md, twenty-third and twenty-fourth sessions). Not where a vertical
#: input wakes the bed at the first step (:meth:`SweepSettings.ringing_modes`, twenty-fifth
#: session)
RAMP_BEATS, DRIVEN_MODE_SHARE = 5, 0.01
#: default f h of a stepped sine's step at f where `output_interval_s` is shorter than it
#: needs (`SweepSettings.step_fh`, :meth:`SweepSettings.communication_step`): the base
#: motion's extrapolation errs as (f h)^3 and, relative to |H|, most where |H| is small; at
#: zero fill the coupled simulator's direct |H| at f h = 6e-3 lies within 2.2e-3 (Z) to
#: 5.0e-3 (thetaZ) of a 2 us step's at 300 Hz, against 6.7e-3 to 1.5e-2 at the f h = 2e-3
#: taken until 2026-12-24, when the extrapolation's error went as (f h)^2
#: (docs/studies/step-size.md)
STEP_FH = 6e-3
#: longest communication step of a stepped sine [s]: the FMU's default (and the longest
#: structural sub-step without particles); the step guard and a sleeping cell's wake-up are
#: judged once per communication step
MAX_STEP_S = 1e-4
#: the sideways locked steps (SweepSettings.locked) of a bed whose spheres can move along its
#: walls, a rolling monolayer or a loose bed of several layers, lie off resonance: where the
#: step's direct |H| moves by less than OFF_RESONANCE_BOUND when the bed's mass, as its model
#: carries it, is given the loss factor BED_LOSS_FACTOR (a complex mass added to the top body,
#: :func:`mgsp_core.structure.modal.added_mass_transmissibility`), twice the largest that
#: shaken patches showed below the rule's limits (0.103 for a monolayer at 0.5 g and 20 Hz,
#: below its 0.53 g; a bed of two layers 0.022 at 0.1 g, below its 0.15 g, 0.057 at 0.2 g;
#: docs/studies/speed-levers.md, twenty-first and twenty-second sessions): the bed's own
#: dissipation there cannot matter. Until the twenty-third session the suspension's six modes
#: were damped at ALIKE_DAMPING instead, a loss in the legs, which at 75-300 Hz moves |H|
#: through the legs' path (up to 10 % at 300 Hz) where a loss in the top body hardly does: X at
#: 25 % fill's 75, 150 and 300 Hz lay within 0.093 % of the rolling bed simulated, and were
#: simulated. Since then (1e-4 m, 1e-4 rad) X and Y at 25 % fill take 75, 150 and 300 Hz too,
#: the rotations at 25 % 33-300 Hz, at 50 and 75 % 36-300 Hz but 100 Hz (thetaZ 42-300 Hz);
#: within 0.37 % of the same steps simulated but the rotations' 33 Hz at 25 % where the
#: simulated step did not settle in 8 s (+0.51-0.55 %; docs/studies/speed-levers.md,
#: twenty-third session). Since the twenty-fifth session the bound is 1 %, half the paper
#: preset's settle tolerance (so a locked step's loss is held at half what a settled simulated
#: step's estimate may err), not 0.25 %: at 1e-4 rad it adds thetaX and thetaY at 25 % fill's
#: 28 Hz, at 50 % 25.5 and 100 Hz, at 75 % 23 Hz, thetaZ at 50 % 100 Hz, at 75 % 36 and
#: 100 Hz (the 100 Hz step, beside the 99.1-99.4 Hz modes, dwelt 5.0-5.2 s simulated), each
#: within 0.61 % of the same step simulated (docs/studies/speed-levers.md, twenty-fifth
#: session); the preset's 100 Hz step is 110 Hz since the twenty-sixth session (PAPER_STEPS_HZ)
OFF_RESONANCE_BOUND = 0.01
BED_LOSS_FACTOR = 0.2


@dataclass(frozen=True)
class SweepSettings:
    """Everything that defines a sweep (SI units).

    Attributes
    ----------
    preset : str
        Name of the preset these settings started from.
    fills : tuple of float
        Fill fractions [-], each in [0, 0.95].
    inputs : tuple of str
        Base input axes (x, y, z, rx, ry, rz).
    excitation : str
        ``"swept"``: the paper's linear swept sine (Eq. 7) from `f_start` to `f_end` in
        `sweep_duration_s`, then `tail_s` of ring-down, FRFs by `estimator`.
        ``"stepped"``: a phase-continuous stepped sine at `frequencies_hz`
        (:mod:`harness.stepped`): each step settles for at least `settle_s`, then windows of
        `measure_s` are measured until the estimate's standard error and drift are within
        `settle_tolerance` or the step has dwelt `max_dwell_s`; the frequency glides to the
        next step over `transition_s`. FRF = ratio of the fundamentals over the second half
        of the step's windows (the steady-state response at the base amplitude, the
        well-defined FRF of the amplitude-dependent particle damper).
    f_start, f_end : float
        Sweep start and end frequency [Hz] (swept).
    sweep_duration_s : float
        Duration of the linear sweep [s].
    tail_s : float
        Zero-input ring-down after the sweep [s] (part of the analysed record).
    frequencies_hz : tuple of float
        Step frequencies [Hz] (stepped), each > 0 and below the Nyquist frequency; kept in
        ascending order (`direction` says in which order they are run).
    direction : str
        Stepped: ``"up"`` runs the steps in ascending frequency, from rest at the lowest;
        ``"down"`` in descending frequency, from rest at the highest (with `step_runs`, each
        run from its own lowest or highest step). A particle damper's steady state near a
        resonance depends on the path to it (docs/studies/sweep-direction.md: thetaZ at 93 %
        fill, 28 Hz, 7-9 % apart); a pair of cases, up and down, shows how far. Results
        hold the steps in ascending frequency either way.
    settle_s, measure_s : float
        Least settle time of a step and length of its measure windows [s] (stepped; each
        rounded up to whole cycles, at least 3).
    settle_tolerance : float
        Bound on the relative standard error and the drift of a step's estimate of the
        transmissibilities of the input's three payload axes, at which the step counts as
        settled [-] (stepped; see :mod:`harness.stepped`); 0 = one window per step after
        `settle_s` (fixed dwell).
    max_dwell_s : float
        Longest dwell of a step, settle included [s] (stepped); a step that reaches it is
        reported as not settled (results variable ``step_settled``).
    peak_resolution_hz : float
        Stepped: steps are added around each peak of the input's own output (its direct
        transmissibility) until the peak's step has measured neighbours within this [Hz]
        (:class:`harness.stepped.PeakRefinement`; the added steps settle and measure as
        the given ones); 0 = only `frequencies_hz`. The frequency axis then differs from
        case to case (the results hold the union, nan where a case has no step).
    transition_s : float
        Duration of the smooth frequency change between steps [s] (stepped).
    step_runs : int
        Stepped: a simulated case's steps are run as this many independent runs of
        contiguous steps (:func:`step_chunks`), each from rest, which the workers run at once,
        so that one case uses as many cores as it has runs; 1 = one run. The result depends
        on it (the first step of each run starts from rest, its neighbours' steady state
        otherwise; the dwell rule judges when each is steady), not on the number of workers.
        Not with `peak_resolution_hz` (a peak at a run's end step is not interior to it).
    ramp_s : float
        C2 taper at each end of the sweep [s].
    output_interval_s : float
        Communication step = output interval [s] of a swept sine, ``f_end < 1 / (2
        output_interval_s)``, and of a stepped sine's steps at and above ``step_fh /
        output_interval_s`` (longer below them); a case runs at :meth:`communication_step`.
    step_fh : float
        Stepped: f h of the communication step h of a step at f where `output_interval_s`
        is shorter than that [-], in (0, 0.5) (below the Nyquist frequency; default
        :data:`STEP_FH`).
    amplitude_m, amplitude_rad : float
        Base displacement amplitude of a translational [m] and a rotational [rad] input
        (without `levels`).
    levels : tuple of float
        Excitation levels, each a dimension value of the results (``level``); empty = the
        one level of `amplitude_m` / `amplitude_rad`. With `level_kind` ``"displacement"``
        the base displacement amplitude [m for translations, rad for rotations]; with
        ``"acceleration"`` the base acceleration amplitude in g (9.80665 m/s^2) for
        translations and, for rotations, the acceleration of the top platform's rim (its
        radius times the angular acceleration) in g; the base then moves ``a / (2 pi f)^2``
        at each frequency f.
    level_kind : str
        ``"displacement"`` or ``"acceleration"`` (see `levels`).
    estimator : str
        FRF estimator of a swept sine. ``"tfestimate"`` (default): Welch H1 with MATLAB's
        defaults (Hamming window, `n_segments` segments, 50 % overlap), as the paper; on a
        fast sweep it biases the peaks of lightly damped modes (measured on the linear
        model: +17 % at zeta = 0.03 for 5-300 Hz in 4 s). ``"full-record"``: the ratio of
        the whole record's spectra, rectangular window, zero-padded 4x; exact for a linear
        system whose record starts at rest and rings down, whatever the sweep rate
        (coherence identically 1).
    n_segments : int
        Welch segments of the ``tfestimate`` estimator (8 = MATLAB's default).
    parameters : dict
        FMU parameters held fixed in every case (see :data:`FMU_PARAMETERS`).
    grid : dict of str -> tuple
        Further FMU parameters swept (each value list adds a dimension to the results).
    alike_cells : int
        Representative cells a case with particles simulates where its input moves every
        cell alike and vertically (:meth:`alike`: Z of the isotropic design), never more
        than its own, and one where its bed is also jammed (:func:`jammed`): 1 = the centre
        cell stands for every cell (the cells' spread inertia carried rigidly,
        :func:`mgsp_core.particles.bed.carried_design`), or at least
        :data:`mgsp_core.config.MIN_REPRESENTATIVE_CELLS` (the cells that match the bed's
        mass and inertia); 0 = every case its own count, jammed or not. Results record each
        case's count (``representative_cells``).
    locked_steps : bool
        Stepped: a case with particles whose input moves every cell alike and vertically
        (:func:`~harness.case_design.moves_alike`) takes the steps at which its locked bed
        (the particles rigidly added to the payload,
        :func:`mgsp_core.particles.bed.locked_bed_design`) keeps every cell's walls below
        the bed's sleep limit, ``particles.sleep_fraction`` of g downward, from that bed's
        linear model instead of simulating them (:meth:`locked`): the bed rides on its floor
        there and moves with it. Any other input does so where the bed is jammed
        (:func:`~harness.case_design.jammed`: its spheres cannot roll) and the walls also
        stay below the sliding limit sideways (where the DEM would put every cell to sleep,
        as the locked bed: :func:`mgsp_core.particles.bed.sleep_limits`), shaken sideways or
        rocked; where its spheres can move along the walls (a monolayer rolls, a loose bed of
        several layers carries 0.93-0.99 of its mass sideways up to about 0.3 g), also off
        resonance (:data:`OFF_RESONANCE_BOUND`). Results say which (``step_locked``). Not with
        `peak_resolution_hz` (a refined peak's neighbours are simulated steps).
    jobs : int
        Local worker processes.
    """

    preset: str = "custom"
    fills: tuple = (0.0, 0.25, 0.5, 0.75, 0.93)
    inputs: tuple = ("x", "z", "rx", "rz")
    excitation: str = "swept"
    f_start: float = 5.0
    f_end: float = 300.0
    sweep_duration_s: float = 4.0
    tail_s: float = 1.0
    ramp_s: float = 0.02
    frequencies_hz: tuple = PAPER_STEPS_HZ
    direction: str = "up"
    settle_s: float = 0.2
    measure_s: float = 0.1
    settle_tolerance: float = 0.02
    max_dwell_s: float = 8.0
    peak_resolution_hz: float = 0.0
    transition_s: float = 0.05
    step_runs: int = 1
    output_interval_s: float = 2e-5
    step_fh: float = STEP_FH
    amplitude_m: float = 1e-5
    amplitude_rad: float = 1e-4
    levels: tuple = ()
    level_kind: str = "displacement"
    estimator: str = "tfestimate"
    n_segments: int = 8
    parameters: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    alike_cells: int = 0
    locked_steps: bool = False
    jobs: int = 2

    # ------------------------------------------------------------ validation
    def validated(self) -> "SweepSettings":
        """Checked and normalised copy; raises :class:`~mgsp_core.validation.InputError` naming
        the setting, its value and what is allowed. FMU parameter values are checked by building
        the design of every grid point, so that a bad value is refused before any case starts."""
        fills = tuple(float(f) for f in _as_tuple(self.fills))
        if not fills:
            fail("fills", self.fills, "give at least one fill fraction")
        for f in fills:
            if not 0.0 <= f <= 0.95:
                fail("fill fraction", f, "must lie in [0, 0.95] (0 = no particles, 0.95 = the largest "
                                         "the DEM packs)")
        inputs = tuple(str(a).lower() for a in _as_tuple(self.inputs))
        if not inputs:
            fail("inputs", self.inputs, "give at least one input axis")
        for a in inputs:
            check_choice("input axis", a, AXES)
        for name, values in (("fills", fills), ("inputs", inputs)):
            if len(set(values)) != len(values):
                fail(name, values, "must not repeat a value")
        for name, check in _FIELD_CHECKS.items():
            check(name, getattr(self, name))
        check_choice("excitation", self.excitation, EXCITATIONS)
        check_choice("level_kind", self.level_kind, LEVEL_KINDS)
        levels = tuple(float(v) for v in _as_tuple(self.levels))
        for v in levels:
            check_positive("level", v)
        if len(set(levels)) != len(levels):
            fail("levels", levels, "must not repeat a value")
        check_choice("estimator", self.estimator, ESTIMATORS)
        if not self.f_end > self.f_start:
            fail("f_end", self.f_end, f"must exceed f_start = {self.f_start:g} Hz")
        nyquist = 0.5 / self.output_interval_s
        below_nyquist = (f"must be below the Nyquist frequency {nyquist:g} Hz of the output interval "
                         f"{self.output_interval_s:g} s; lower it or the output interval")
        if not self.f_end < nyquist:
            fail("f_end", self.f_end, below_nyquist)
        if self.ramp_s > self.sweep_duration_s / 2:
            fail("ramp_s", self.ramp_s, f"must be <= half the sweep duration = {self.sweep_duration_s / 2:g} s")
        steps = tuple(float(f) for f in _as_tuple(self.frequencies_hz))
        if not steps:
            fail("frequencies_hz", self.frequencies_hz, "give at least one step frequency")
        for f in steps:
            if not 0 < f < nyquist:
                fail("step frequency", f, below_nyquist)
        if len(set(steps)) != len(steps):
            fail("frequencies_hz", steps, "must not repeat a value")
        steps = tuple(sorted(steps))
        check_choice("direction", self.direction, DIRECTIONS)
        if self.direction != "up" and self.excitation != "stepped":
            fail("direction", self.direction, "must be 'up' for a swept sine (it runs from f_start up to "
                                              "f_end, the paper's Eq. 7)")
        if self.step_runs > 1:
            if self.excitation != "stepped":
                fail("step_runs", self.step_runs, "must be 1 for a swept sine (one record)")
            if self.step_runs > len(steps):
                fail("step_runs", self.step_runs, f"must be at most the number of steps, {len(steps)}")
            if self.peak_resolution_hz > 0:
                fail("step_runs", self.step_runs, "must be 1 with peak_resolution_hz > 0 (a peak at a run's "
                                                  "end step would not be refined)")
        params = {k: _coerce(k, v) for k, v in dict(self.parameters).items()}
        grid = {}
        for k, values in dict(self.grid).items():
            if k in ("fill_fraction", "fills"):
                fail(f"grid.{k}", values, "sweep fill fractions with 'fills', not the grid")
            vals = tuple(_coerce(k, v) for v in _as_tuple(values))
            if not vals:
                fail(f"grid.{k}", values, "give at least one value")
            if k in params:
                fail(f"grid.{k}", values, f"{k} is also a fixed parameter")
            grid[k] = vals
        out = dataclasses.replace(self, fills=fills, inputs=inputs, frequencies_hz=steps, levels=levels,
                                  parameters=params, grid=grid)
        for combo in itertools.product(*grid.values()):  # every grid point's design is valid
            fmu_design({**params, **dict(zip(grid, combo)), "fill_fraction": max(fills)})
        return out

    # ------------------------------------------------------------ derived
    @property
    def band_hz(self) -> tuple:
        """Lowest and highest excited frequency [Hz]."""
        if self.excitation == "swept":
            return self.f_start, self.f_end
        return min(self.frequencies_hz), max(self.frequencies_hz)

    def run_order(self) -> tuple:
        """The step frequencies [Hz] in the order they are run (`direction`)."""
        return tuple(sorted(self.frequencies_hz, reverse=self.direction == "down"))

    def step_cycles(self, frequencies=None) -> tuple:
        """Settle and measure cycles of each step (``settle_s``, ``measure_s`` rounded up) of
        `frequencies` [Hz] in the order given (default :meth:`run_order`)."""
        from harness.stepped import cycles

        f = self.run_order() if frequencies is None else frequencies
        return cycles(self.settle_s, f, STEP_MIN_CYCLES), cycles(self.measure_s, f, STEP_MIN_CYCLES)

    def dwell_rule(self, frequencies=None, *, modes_hz):
        """The stepped sine's :class:`harness.stepped.DwellRule` of these settings for the steps
        `frequencies` [Hz] in the order given (default :meth:`run_order`), run from rest: the
        first step ramps up over STEP_RAMP_CYCLES, or over RAMP_BEATS beats against the
        nearest of `modes_hz` [Hz] (:meth:`ringing_modes`; given, empty for none) within the
        windows' line separation (at most half of ``max_dwell_s``; its settle cycles at least
        the ramp's)."""
        from harness.stepped import DwellRule

        f = self.run_order() if frequencies is None else tuple(frequencies)
        settle, measure = self.step_cycles(f)
        ramp = STEP_RAMP_CYCLES
        if len(modes_hz) and len(f):
            beat = float(np.min(np.abs(np.asarray(modes_hz, dtype=float) - f[0])))
            if beat < LINE_SEPARATION_CYCLES / self.measure_s:
                longest = math.floor(0.5 * self.max_dwell_s * f[0])
                beats = math.ceil(RAMP_BEATS * f[0] / beat) if beat > 0.0 else longest
                ramp = max(ramp, min(beats, longest))
                settle[0] = max(int(settle[0]), ramp)  # step_cycles' arrays are the rule's own
        return DwellRule(settle, measure, float(self.transition_s), ramp,
                         tolerance=float(self.settle_tolerance), max_dwell_s=float(self.max_dwell_s))

    def driven_modes(self, parameters: dict, axis: str) -> np.ndarray:
        """Frequencies [Hz] of the suspension's six modes that input `axis` drives in its judged
        outputs (:data:`PAPER_OUTPUTS`) in a case with these FMU parameter values: the still
        bed's (:meth:`locked_model`), or the bare structure's without particles; those whose
        modal residue (payload CM per base) is at least DRIVEN_MODE_SHARE of the largest."""
        from mgsp_core.structure.modal import reduced_model

        rm = self.locked_model(parameters, axis)
        if rm is None:
            rm = reduced_model(fmu_design(parameters))
        k, rows = AXES.index(axis), [AXES.index(o) for o in PAPER_OUTPUTS[axis]]
        residue = np.max(np.abs(rm.phi_top[rows, :6] * rm.participation[:6, k]), axis=0)
        return rm.frequencies_hz[:6][residue >= DRIVEN_MODE_SHARE * residue.max()]

    def ringing_modes(self, parameters: dict, axis: str, frequency: float, amplitude: float,
                      amplitude_kind: str = "displacement") -> np.ndarray:
        """The driven modes (:meth:`driven_modes`) [Hz] that a run of a case with these FMU
        parameter values on input `axis` started from rest at `frequency` [Hz] would leave
        ringing at the structure's damping, at this base amplitude (as :meth:`locked` takes
        it): none where the input moves the cells alike and vertically
        (:func:`~harness.case_design.moves_alike`) and the still bed's steady vertical
        acceleration at the cells there reaches the limit where they wake (the lift-off limit
        of :meth:`locked`, ``particles.sleep_fraction`` of g): the woken beds' impacts
        damp the axial mode many times the structure's 1/600 (Z/Z peaks of 7.5-20 at 25-93 %
        fill), and the knock's ringing dies within the step's least dwell (docs/studies/
        speed-levers.md, twenty-fifth session); else the driven modes."""
        modes = self.driven_modes(parameters, axis)
        if parameters.get("fill_fraction", 0.0) <= 0.0 or not moves_alike(parameters, axis):
            return modes
        rm, reach_m, lift, _, _ = _still_bed(parameters, True)
        vertical = _wall_accelerations(rm, reach_m, axis, [frequency], amplitude, amplitude_kind)[0]
        return modes[:0] if 0.0 < lift <= vertical[0] else modes

    def case_dwell_rule(self, parameters: dict, axis: str, amplitude: float,
                        amplitude_kind: str = "displacement"):
        """The :meth:`dwell_rule` of one run of a case with these FMU parameter values on input
        `axis` over :meth:`run_order` from rest, at this base amplitude: its start ramp against
        the :meth:`ringing_modes` of its first step."""
        order = self.run_order()
        return self.dwell_rule(order, modes_hz=self.ringing_modes(parameters, axis, order[0], amplitude,
                                                                  amplitude_kind))

    def refinement(self, output: int, resolution_hz: float | None = None):
        """The :class:`harness.stepped.PeakRefinement` of these settings for output row `output`
        (None without one), at `peak_resolution_hz` unless `resolution_hz` [Hz] is given."""
        from harness.stepped import PeakRefinement

        if self.excitation != "stepped" or self.peak_resolution_hz == 0:
            return None
        return PeakRefinement(output=output, resolution_hz=float(resolution_hz or self.peak_resolution_hz),
                              settle_s=float(self.settle_s), measure_s=float(self.measure_s),
                              least_cycles=STEP_MIN_CYCLES)

    def excitation_label(self) -> str:
        """One line describing the excitation."""
        amp = (f"levels {', '.join(f'{v:g}' for v in self.levels)} ({self.level_label()})" if self.levels
               else f"amplitude {self.amplitude_m:g} m / {self.amplitude_rad:g} rad")
        if self.excitation == "swept":
            return (f"linear swept sine {self.f_start:g}-{self.f_end:g} Hz in {self.sweep_duration_s:g} s "
                    f"(paper Eq. 7), C2 taper {self.ramp_s:g} s, tail {self.tail_s:g} s, {amp}, "
                    f"communication step {self.output_interval_s:g} s")
        dwell = (f"measured in {self.measure_s:g} s windows until the estimate's standard error and "
                 f"drift are within {100 * self.settle_tolerance:g} % or {self.max_dwell_s:g} s have passed"
                 if self.settle_tolerance > 0 else f"measured {self.measure_s:g} s")
        steps = f"{len(self.frequencies_hz)} steps" + (
            f" and more around each peak until it is located within {self.peak_resolution_hz:g} Hz"
            if self.peak_resolution_hz else "") + (
            f" in {self.step_runs} independent runs of contiguous steps, each from rest" if self.step_runs > 1 else "") + (
            ", run downward (highest first)" if self.direction == "down" else "")
        return (f"stepped sine, {steps} {self.band_hz[0]:g}-{self.band_hz[1]:g} Hz, "
                f"phase-continuous ({self.transition_s:g} s glides), each settled >= {self.settle_s:g} s and "
                f"{dwell} (>= {STEP_MIN_CYCLES} cycles each), {amp}, communication step per step "
                f"f h = {self.step_fh:g} within {self.output_interval_s:.3g}-{MAX_STEP_S:g} s (whole DEM "
                f"steps with particles)")

    def amplitude(self, axis: str) -> float:
        """Base displacement amplitude for an input axis without levels [m or rad]."""
        return self.amplitude_rad if axis.startswith("r") else self.amplitude_m

    def base_amplitude(self, axis: str, level: float | None, rim_radius_m: float) -> tuple:
        """The base motion of an input axis at a level (None: no levels): (amplitude,
        amplitude kind) as :func:`harness.excitation.linear_sweep` and the stepped sine take
        them, [m or rad] for ``"displacement"``, [m/s^2 or rad/s^2] for ``"acceleration"``;
        `rim_radius_m` [m] is the top platform's radius (a rotation's level at its rim)."""
        if level is None:
            return self.amplitude(axis), "displacement"
        if self.level_kind == "displacement":
            return level, "displacement"
        a = level * STANDARD_GRAVITY_M_S2
        return (a / rim_radius_m if axis.startswith("r") else a), "acceleration"

    def level_label(self) -> str:
        """Unit and meaning of the ``level`` dimension."""
        if self.level_kind == "displacement":
            return "base displacement amplitude [m for translations, rad for rotations]"
        return "base acceleration amplitude [g; for rotations at the top platform's rim]"

    def frf_settings(self, n_samples: int):
        """The :class:`harness.frf.WelchSettings` of this estimator for a record of `n_samples`."""
        from harness.frf import WelchSettings

        if self.estimator == "tfestimate":
            return WelchSettings(n_segments=self.n_segments)
        return WelchSettings(window="boxcar", n_segments=1, nfft=1 << int(np.ceil(np.log2(4 * n_samples))))

    def estimator_label(self) -> str:
        """One line saying how the FRFs were estimated."""
        if self.excitation == "stepped" and self.settle_tolerance > 0:
            return (f"ratio of the fundamentals (least squares at the step frequency, with up to {ESTIMATE_LINES} "
                    "ringing modes fitted beside it where they lie apart from it over the estimate: step_lines_hz) "
                    "over the second half of each step's measure windows")
        if self.excitation == "stepped":
            return "ratio of the fundamentals (least squares at the step frequency) over each step's measure window"
        if self.estimator == "tfestimate":
            return (f"H1, Welch (Hamming, {self.n_segments} segments, 50 % overlap, MATLAB tfestimate "
                    f"defaults)")
        return "H1 over the full record (one segment, rectangular window, zero-padded 4x)"

    def excitation_key(self) -> dict:
        """The settings that determine one case's result besides its own coordinates."""
        d = dataclasses.asdict(self)
        for k in ("preset", "fills", "inputs", "grid", "jobs", "levels"):
            d.pop(k)  # the case's own coordinates, or no part of its result
        if d["level_kind"] == "displacement":  # the key of the settings before the field existed
            d.pop("level_kind")
        for k, off in (("peak_resolution_hz", 0.0), ("step_runs", 1), ("direction", "up")):
            if d[k] == off:  # the key of the settings before the field existed
                d.pop(k)
        if d["excitation"] == "stepped" and d["settle_tolerance"] > 0:
            # the dwell rule fits each step's ringing lines, in longer windows beside a known
            # line (harness.stepped)
            d["step_line"] = "largest, longer windows beside a known line"
            # since 2026-12-24 the estimate fits up to ESTIMATE_LINES lines found over its own
            # samples: every simulated step's estimate changed, so none computed before is reused
            d["estimate_lines"] = [ESTIMATE_LINES, "over the estimate's samples"]
        if set(self.grid.get("seed", ())) | {self.parameters.get("seed", 0)} != {0}:
            # another seed holds seed 0's particle count since 88625ba (packing.COUNT_SEED):
            # its cases computed before are not reused (seed 0's are, unchanged)
            d["particle_count"] = "seed 0's column"
        if not d["locked_steps"]:  # the key of the settings before the field existed
            d.pop("locked_steps")
        else:
            d["locked_rule"] = "vertical at the cells below sleep_fraction g, tilt at the platform radius"
            # since 2026-12-24 also sideways inputs on a jammed bed, below the sliding limit,
            # and since the twenty-second session rocked ones too (thetaX, thetaY): their cases
            # at 93 % fill changed, so none computed before is reused
            d["locked_sideways"] = ["jammed, below sleep_fraction x friction x g", "rocked too"]
            # since 2026-12-24 a bed one sphere deep too, from its rolling bed (2/7 of its mass
            # sideways) below sleep_fraction x 3.5 x wall friction x g: X and thetaZ at 25 % fill
            from mgsp_core.particles.bed import ROLLING_SHARE

            d["locked_rolling"] = ["monolayer", list(ROLLING_SHARE), "sleep_fraction x 3.5 x wall friction x g"]
            # since the twenty-second session a loose bed of several layers too, from the locked
            # bed below sleep_fraction x friction x g and off resonance: 50 and 75 % fill
            d["locked_loose"] = ["several layers, below sleep_fraction x friction x g", OFF_RESONANCE_BOUND]
            # since the twenty-third session off resonance by a loss in the bed, not in the
            # legs: the rolling and loose beds' cases changed
            # and since the twenty-fifth within 1 %, not 0.25 %: the rolling and loose beds'
            # rotation cases changed
            d["off_resonance"] = ["bed's carried mass with a loss factor", BED_LOSS_FACTOR, OFF_RESONANCE_BOUND]
        if d["alike_cells"] == 0:  # the key of the settings before the field existed
            d.pop("alike_cells")
        else:
            d["alike_rule"] = [ALIKE_BOUND, ALIKE_DAMPING, ALIKE_FREQUENCIES_HZ[0], ALIKE_FREQUENCIES_HZ[-1],
                               len(ALIKE_FREQUENCIES_HZ), "one cell where jammed"]
        d["communication_step"] = "whole DEM steps"  # communication_step(), not output_interval_s itself
        # the base motion extrapolated from a quadratic inside a step since 2026-12-24
        # (mgsp_core.coupled.kernels.base_derivatives): every simulated case changed a little
        d["base_extrapolation"] = "quadratic"
        # a jammed bed's cells sleep sideways below its sliding limit since 2026-12-24
        # (mgsp_core.particles.bed.sleep_limits): cases at 93 % fill changed, so none computed
        # before is reused (the key is the settings', whatever their fills)
        d["jammed_sleep"] = "sideways below sleep_fraction x friction x g"
        if d["excitation"] == "stepped":
            d["max_step_s"] = MAX_STEP_S  # and per step (communication_step(frequency=...))
            # since the twenty-fourth session a run's first step near a driven mode starts
            # over RAMP_BEATS beats (dwell_rule): every case so started changed; since the
            # twenty-fifth not where a vertical input wakes the bed there (ringing_modes)
            d["start_ramp"] = [RAMP_BEATS, "beats against the nearest driven mode", DRIVEN_MODE_SHARE,
                               "none where a vertical input wakes the bed"]
        else:
            d.pop("step_fh")  # a swept sine runs at one step
        return d

    def communication_step(self, parameters: dict, frequency: float | None = None) -> float:
        """The communication step [s] of a case with these FMU parameter values, for a step of
        a stepped sine at `frequency` [Hz] (None: a swept sine): `output_interval_s`, for a step
        the longer ``step_fh / frequency`` up to :data:`MAX_STEP_S`; with particles the
        longest whole number of the FMU's DEM steps within it. The coupled step cuts a
        communication step into the fewest equal DEM steps no longer than the DEM's own, so
        2e-5 s would take 7 of 2.86 us where the DEM asks for 3.24 us (13 % more DEM steps);
        6 of 3.24 us take 1.95e-5 s. The paper preset's steps up to 55 Hz run at 30 DEM
        steps, 9.7e-5 s, its 300 Hz step at 6, 1.95e-5 s."""
        h = self.output_interval_s
        if frequency is not None:
            h = max(h, min(self.step_fh / frequency, MAX_STEP_S))
        if parameters.get("fill_fraction", 0.0) <= 0.0:
            return h
        dt = auto_dem_time_step(parameters)
        return h if dt >= h else math.floor(h / dt + 1e-9) * dt

    def locked(self, parameters: dict, axis: str, frequencies_hz, amplitude: float,
               amplitude_kind: str = "displacement") -> np.ndarray:
        """Which steps (bool, one per frequency in `frequencies_hz` [Hz]) of a case with these
        FMU parameter values on input `axis`, at this base amplitude (:meth:`base_amplitude`:
        [m or rad], or [m/s^2 or rad/s^2] for ``"acceleration"``), its locked bed answers
        (`locked_steps`): where the locked bed's steady vertical acceleration at the cells,
        bounded by the payload's vertical plus its tilt times the top platform's radius,
        stays below ``particles.sleep_fraction`` of g, for an input that moves the cells alike
        and vertically (:func:`~harness.case_design.moves_alike`); for any other input where
        the bed is jammed (:func:`~harness.case_design.jammed`: its spheres cannot roll), and
        the sideways acceleration at the cells, the payload's horizontal plus its twist times
        the radius, stays below the sliding limit too (``sleep_fraction`` times the friction
        coefficient times g: where the DEM would simulate every cell asleep), shaken sideways
        or rocked; and likewise for a bed one sphere deep (:func:`~harness.case_design.
        monolayer`), whose spheres roll, from its rolling bed's model (:func:`~harness.case_design.
        rolling_bed_model`: 2/7 of its mass sideways) below the rolling limit (where its
        spheres would start to slip), and for a loose bed of several layers from the locked
        bed below the jammed bed's sliding limit (up to which such a bed carried 0.93-0.99 of
        its mass sideways in the simulated steps), both off resonance (where the bed given a
        loss, :data:`BED_LOSS_FACTOR`, moves |H| by less than :data:`OFF_RESONANCE_BOUND`;
        a band so entered near its modes starts over RAMP_BEATS beats, :meth:`dwell_rule`);
        :meth:`locked_model` says which model. All False without `locked_steps`, with a peak
        refinement, without particles or with sleeping off (``sleep_fraction`` 0)."""
        f = np.asarray(frequencies_hz, dtype=float)
        if (not self.locked_steps or self.excitation != "stepped" or self.peak_resolution_hz > 0
                or parameters.get("fill_fraction", 0.0) <= 0.0):
            return np.zeros(f.size, dtype=bool)
        alike = moves_alike(parameters, axis)
        rm, reach_m, lift, slide, carried = _still_bed(parameters, alike)
        if lift <= 0.0:
            return np.zeros(f.size, dtype=bool)
        vertical, sideways, h = _wall_accelerations(rm, reach_m, axis, f, amplitude, amplitude_kind)
        below = vertical < lift
        if not alike:
            below &= sideways < slide
        if not (alike or jammed(parameters)):  # rolling or loose: off resonance only
            from mgsp_core.structure.modal import added_mass_transmissibility

            k = AXES.index(axis)
            lossy = added_mass_transmissibility(rm, f, -1j * BED_LOSS_FACTOR * carried)
            below &= np.abs(np.abs(lossy[k, k]) / h[k] - 1.0) < OFF_RESONANCE_BOUND
        return below

    def locked_model(self, parameters: dict, axis: str):
        """The reduced model that answers the locked steps (:meth:`locked`) of a case with these
        FMU parameter values on input `axis`: the locked bed's, or the rolling bed's for a
        sideways input on a bed one sphere deep; None without particles."""
        if parameters.get("fill_fraction", 0.0) <= 0.0:
            return None
        return _still_bed(parameters, moves_alike(parameters, axis))[0]

    def case_parameters(self, parameters: dict, axis: str) -> dict:
        """The FMU parameter values of a case on input `axis`: `parameters` with the
        representative cells lowered to `alike_cells` where the case has particles and its
        input moves every cell alike and vertically (:func:`~harness.case_design.moves_alike`), and
        to one cell for all where its bed is also jammed (:func:`~harness.case_design.jammed`)."""
        if self.alike_cells == 0:
            return parameters
        own = simulated_cells(parameters)
        if own == 0 or not moves_alike(parameters, axis):
            return parameters
        fewer = 1 if jammed(parameters) else self.alike_cells
        if fewer >= own:
            return parameters
        return {**parameters, "representative_cells": fewer}

    def digest(self) -> str:
        """Short hash of :meth:`excitation_key` (cases computed under other settings are not reused)."""
        blob = json.dumps(self.excitation_key(), sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()[:12]

    def to_dict(self) -> dict:
        """Plain dict (for results' attributes and the settings file written beside them)."""
        d = dataclasses.asdict(self)
        d["fills"], d["inputs"] = list(self.fills), list(self.inputs)
        d["frequencies_hz"] = list(self.frequencies_hz)
        d["levels"] = list(self.levels)
        d["grid"] = {k: list(v) for k, v in self.grid.items()}
        return d


#: the scalar settings' checks (the rest, which relate settings, are in SweepSettings.validated)
_FIELD_CHECKS = {
    **dict.fromkeys(("f_start", "f_end", "sweep_duration_s", "output_interval_s", "amplitude_m",
                     "amplitude_rad", "settle_s", "measure_s", "max_dwell_s", "transition_s"),
                    check_positive),
    **dict.fromkeys(("tail_s", "ramp_s", "peak_resolution_hz"), check_non_negative),
    "settle_tolerance": lambda name, v: check_range(name, v, 0.0, 1.0, hi_open=True),
    "step_fh": lambda name, v: check_range(name, v, 0.0, 0.5, lo_open=True, hi_open=True),  # below Nyquist
    "n_segments": lambda name, v: check_integer(name, v, 1),
    "alike_cells": lambda name, v: check_cell_count(name, v, zero="each case its own count"),
    "step_runs": lambda name, v: check_integer(name, v, 1),
    "locked_steps": lambda name, v: None if isinstance(v, bool) else fail(name, v, "must be true or false"),
    "jobs": lambda name, v: check_integer(name, v, 1),
}


def step_chunks(frequencies_hz, runs: int, simulated=None) -> list:
    """The step frequencies [Hz] of each of `runs` independent runs: the steps in ascending
    order cut into `runs` contiguous chunks whose sizes differ by at most one, or, given
    `simulated` (bool, one per step in ascending order), whose simulated steps do (the
    others, locked steps, cost nothing: :meth:`SweepSettings.locked`)."""
    f = np.sort(np.asarray(frequencies_hz, dtype=float))
    sim = np.ones(f.size, dtype=bool) if simulated is None or not np.any(simulated) else np.asarray(simulated)
    at = np.flatnonzero(sim)
    firsts = [int(at[c[0]]) for c in np.array_split(np.arange(at.size), runs)[1:] if c.size]
    return [tuple(float(v) for v in c) for c in np.split(f, firsts)]


def _as_tuple(v):
    if isinstance(v, str):
        return tuple(s.strip() for s in v.split(",") if s.strip())
    if isinstance(v, (int, float)):
        return (v,)
    return tuple(v)


def _coerce(name, value):
    """An FMU parameter's value converted to its declared type (its range is checked later)."""
    if name not in FMU_PARAMETERS:
        fail("FMU parameter", name, f"unknown; choose from {', '.join(FMU_PARAMETERS)} (fill "
                                    f"fractions are set with 'fills')")
    kind = FMU_PARAMETERS[name]
    try:
        if kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        return kind(value)
    except (TypeError, ValueError):
        fail(name, value, f"must be {kind.__name__}")


#: the presets' base amplitudes, inside the operating envelope (docs/harness.md, The operating
#: envelope). 1e-4 m (0.36 g at 30 Hz) lifts the beds near the suspension modes; with particles
#: the steady-state translational peaks stay below about 26 (measured, 25 % fill), so the
#: bellows move at most about 2.6 mm of their 5 mm. 1e-4 rad keeps every flexure elastic at
#: the rotational resonance even undamped: the exact zero-fill peak (about 300) bends the worst
#: hinge 0.040 rad, strain 6.0e-3 against 7.3e-3, with a 4.1 mm stroke (tests/test_sweep.py);
#: at the earlier 1e-3 rad the 25 % fill's steady thetaX peak (79) bent them past yield. At
#: zero fill the translational resonance is beyond the stroke limit at any level above about
#: 2e-5 m (undamped, 300 x): those exact columns are marked.
PRESET_AMPLITUDE_M, PRESET_AMPLITUDE_RAD = 1e-4, 1e-4

#: the quick preset: the paper's grid at a fidelity that finishes in about 10 minutes on 2 cores.
#: Cheaper than converged, all recorded in the results: the band of the suspension modes
#: (10-60 Hz, where every peak the paper reports lies) swept in 6 s with a 1 s tail and a
#: 1e-4 s communication step (f_max h = 6e-3; with particles 5 DEM steps, 9.36e-5 s); 7 representative cells (mass- and
#: inertia-matched) instead of 19; the particle modulus softened to 6e7 Pa (DEM step about
#: 1.9e-5 s; the Hertz contact time, about 0.2 ms, stays under 1 % of the 30 Hz period; not
#: converged: up to about 20 % off in dissipated power, docs/studies/modulus-cells.md); and a
#: base amplitude of 1e-4 m / 1e-4 rad (:data:`PRESET_AMPLITUDE_M`, :data:`PRESET_AMPLITUDE_RAD`).
#: Welch resolution is about
#: 0.6 Hz: the undamped peak (zeta = 1/600, about 300) is still smeared to a fraction of it.
QUICK = SweepSettings(preset="quick", f_start=10.0, f_end=60.0, sweep_duration_s=6.0, tail_s=1.0,
                      ramp_s=0.02, output_interval_s=1e-4, amplitude_m=PRESET_AMPLITUDE_M,
                      amplitude_rad=PRESET_AMPLITUDE_RAD,
                      estimator="tfestimate",
                      parameters={"representative_cells": 7, "particle_youngs_modulus": 6e7})


def _wall_accelerations(rm, reach_m: float, axis: str, frequencies_hz, amplitude: float,
                        amplitude_kind: str = "displacement") -> tuple:
    """(vertical, sideways, |H|) of model `rm` driven on `axis` at `amplitude` (as
    :meth:`SweepSettings.locked` takes it) at `frequencies_hz` (n_f,) [Hz]: the steady vertical
    acceleration at the cells, bounded by the payload's vertical plus its tilt times `reach_m`
    [m], and the sideways one, its horizontal plus its twist times `reach_m`, both (n_f,)
    [m/s^2]; and the payload's |H| per base (6, n_f)."""
    from mgsp_core.structure.modal import modal_transmissibility

    f = np.asarray(frequencies_hz, dtype=float)
    w2 = (2.0 * np.pi * f) ** 2
    base = amplitude / w2 if amplitude_kind == "acceleration" else np.full(f.size, float(amplitude))
    h = np.abs(modal_transmissibility(rm, f)[:, AXES.index(axis), :])
    vertical = w2 * base * (h[2] + reach_m * np.hypot(h[3], h[4]))
    sideways = w2 * base * (np.hypot(h[0], h[1]) + reach_m * h[5])
    return vertical, sideways, h


def _still_bed(parameters: dict, alike: bool):
    """(reduced model, reach [m], lift-off limit [m/s^2], sideways limit [m/s^2], carried
    mass (6, 6) [kg, kg m, kg m^2]) of the bed
    that answers a case's locked steps (:meth:`SweepSettings.locked`): the rolling bed's for a
    sideways input on a bed one sphere deep, the locked bed's for any other."""
    if not alike and monolayer(parameters):
        return rolling_bed_model(parameters)
    return locked_bed_model(parameters)


#: the paper preset: the steady-state transmissibility at the presets' base amplitude,
#: by a phase-continuous stepped sine over the paper's 5-300 Hz (every 0.5 Hz over the
#: suspension modes) that dwells at each step until the estimate's standard error and drift
#: are within 2 % (at least 0.2 s, at most 8 s; 0.1 s windows), with 14 representative cells
#: and the design's particle modulus, 2e9 Pa. 14 cells, not 7: with 7 the rotations at 25 %
#: fill were not converged (doubling them moved thetaX by +10 % and thetaZ by +21 %; a
#: rotation moves a cell in proportion to its radius, and 7 cells sample that too coarsely).
#: 2e9 Pa, not the quick preset's 6e7 Pa: shaken beds at 2e9 Pa dissipate within about 5 %
#: of 2e10 Pa, at 6e7 Pa up to about 20 % off, and the Z/Z peak at 75 % fill moves +14 %
#: from 6e7 to 2e9 Pa (docs/studies/modulus-cells.md, docs/studies/particle-modulus.md).
#: The Z input moves every cell alike and vertically (:data:`ALIKE_BOUND`), so its cases
#: simulate 7 cells, the fewest that match the bed's mass and inertia (`alike_cells`; since
#: 2026-12-22, half the DEM of 14; measured on whole cases in docs/studies/speed-levers.md,
#: fourteenth session; not X: its peak at 93 % fill moved -5.0 % at 7 cells), and one cell
#: for all where the bed is jammed (:func:`jammed`: 93 % fill; since 2026-12-24, 0.40 of the
#: 7 cells' CPU time for the whole case, 0.21 on its resonant steps, sixteenth session).
#: Its steps at which the locked bed keeps the cells below half a g (5-20 Hz and 55-300 Hz
#: at 1e-4 m) come from the locked bed's linear model (`locked_steps`; since 2026-12-24:
#: within 0.81 % of every step simulated, 0.37-0.38 of the CPU time, seventeenth session);
#: so do the sideways inputs' steps at 93 % fill, where the bed is jammed, that also keep the
#: cells below the sliding limit, where the DEM puts every cell to sleep (X and Y 5-15 Hz,
#: thetaZ and the rocking thetaX and thetaY 5-23 and 36-300 Hz; since 2026-12-24, nineteenth
#: session: within 0.64 % of the same steps simulated, 1.4 % at thetaZ's 300 Hz; thetaX and
#: thetaY since the twenty-second session: thetaX within 0.70 % of its steps simulated); at
#: 25 % fill the sideways inputs' steps off resonance below the rolling limit from the rolling
#: bed (twenty-first session), at 50 and 75 % those below the sliding limit from the locked bed
#: (X and Y 5-15 Hz, the rotations 7-8 steps; within 0.58 % of the same steps simulated,
#: twenty-second session; the rotations 12-15 steps since the twenty-fifth session's 1 %
#: off-resonance bound, :data:`OFF_RESONANCE_BOUND`).
#: The convergence study of this preset is in docs/studies/convergence-paper-preset.md (run
#: at 6e7 Pa). A swept sine's H1 is not converged at affordable sweep rates for the particle
#: damper (its peaks fall as the sweep slows). The communication step is STEP_FH / f per step,
#: from 2e-5 s at 300 Hz to 1e-4 s at 60 Hz and below (:meth:`SweepSettings.communication_step`):
#: until 2026-12-22 every step ran at 2e-5 s, where the base motion's linear extrapolation put
#: |H| at 300 Hz 6.5-15 % off at zero fill; until 2026-12-24 at f h = 2e-3 (1.5 % off); the
#: quadratic extrapolation since then keeps 2e-5 s within 0.5 % (docs/studies/step-size.md).
PAPER = SweepSettings(preset="paper", excitation="stepped", frequencies_hz=PAPER_STEPS_HZ,
                      settle_s=0.2, measure_s=0.1, settle_tolerance=0.02, max_dwell_s=8.0,
                      transition_s=0.05, output_interval_s=STEP_FH / PAPER_STEPS_HZ[-1],
                      amplitude_m=PRESET_AMPLITUDE_M, amplitude_rad=PRESET_AMPLITUDE_RAD,
                      parameters={"representative_cells": 14}, alike_cells=7, locked_steps=True)

PRESETS = {"quick": QUICK, "paper": PAPER}


def preset(name: str) -> SweepSettings:
    """A preset by name ('quick' or 'paper')."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"unknown preset {name!r}: choose from {', '.join(PRESETS)}") from None


_FIELDS = {f.name for f in dataclasses.fields(SweepSettings)} - {"preset"}


def apply_overrides(settings: SweepSettings, overrides: dict) -> SweepSettings:
    """Copy with the fields in `overrides` replaced (``parameters``/``grid`` merged, not replaced)."""
    changes = {}
    for k, v in overrides.items():
        if k not in _FIELDS:
            if k in FMU_PARAMETERS:  # a bare FMU parameter is a fixed parameter
                changes.setdefault("parameters", dict(settings.parameters))[k] = v
                continue
            raise InputError(f"unknown setting {k!r}: choose from {', '.join(sorted(_FIELDS))} "
                                f"or an FMU parameter ({', '.join(FMU_PARAMETERS)})")
        if k in ("parameters", "grid"):
            if not isinstance(v, dict):
                raise InputError(f"{k} must be a table of name = value")
            merged = dict(changes.get(k, getattr(settings, k)))
            merged.update(v)
            changes[k] = merged
        else:
            changes[k] = v
    return dataclasses.replace(settings, **changes)


def load_toml(path) -> dict:
    """Overrides from a TOML file (top-level fields, ``[parameters]``, ``[grid]``)."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise InputError(f"cannot read settings file {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"settings file {path}: {exc}") from None


def parse_assignment(text: str) -> tuple[str, object]:
    """``name=value`` from the command line; the value is read as TOML if it parses, else a string."""
    name, sep, raw = text.partition("=")
    if not sep or not name.strip():
        raise InputError(f"--set {text!r}: expected name=value")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return name.strip(), value

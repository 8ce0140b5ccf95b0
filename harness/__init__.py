"""The harness: drives the MGSP FMU through fmpy as a co-simulation master does.

Excitations (:mod:`~harness.excitation`, :mod:`~harness.stepped`) -> the FMU master
(:mod:`~harness.master`) -> FRF estimation (:mod:`~harness.frf`) -> sweeps over fill
fractions and parameters, local or on dask (:mod:`~harness.presets`, :mod:`~harness.sweep`,
:mod:`~harness.convergence`) -> results and figures (:mod:`~harness.results`,
:mod:`~harness.figures`); :mod:`harness.cli` is the ``mgsp`` command line over them.
"""

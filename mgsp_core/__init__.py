"""MGSP physics: a particle-damped modified Gough-Stewart vibration isolator.

Data flows one way, each layer importing only those below it:

* :mod:`~mgsp_core.validation` (the input error and its checks), :mod:`~mgsp_core.cache`
  (the on-disk caches), :mod:`~mgsp_core.config` (validated SI dataclasses of a design) and
  :mod:`~mgsp_core.interface` (axes, FMU variables, parameters, units);
* :mod:`mgsp_core.structure`: geometry and isotropic design -> beam-element model -> the
  reduced model (the one interface between the structure and everything else) -> the
  python-control reference and the design summary;
* :mod:`mgsp_core.particles`: honeycomb cells, settled packings, the DEM kernels and the bed
  that builds their arrays, the shaken-cell experiment;
* :mod:`mgsp_core.coupled`: structure and particles advanced together.

Numeric kernels (``kernels`` modules) are plain numba functions over SI arrays with no I/O;
the thin layers beside them turn the dataclasses into arrays. Compiled kernels are cached
under :func:`mgsp_core.cache.numba_dir` (unless ``$NUMBA_CACHE_DIR`` is set).
"""

import os as _os

from mgsp_core import cache as _cache

__version__ = "0.1.0"

_cache.configure_numba(_os.path.dirname(_os.path.abspath(__file__)))

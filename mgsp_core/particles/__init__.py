"""The damping particles: the honeycomb's cells and the representative ones, settled beds,
the DEM kernels (numba) and the layer that builds their arrays, and the shaken-cell
experiment. Imports the configuration and the structure's geometry below it."""

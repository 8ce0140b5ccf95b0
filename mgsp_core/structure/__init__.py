"""The structure: joint geometry and isotropic design, the beam-element model, its modal
reduction (the one interface to the rest), the python-control linear reference and the
design summary. Imports only the configuration below it."""

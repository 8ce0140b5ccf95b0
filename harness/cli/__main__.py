"""``python -m harness.cli``: the ``mgsp`` command (for scripts that run it with a given interpreter)."""

import sys

from harness.cli import main

sys.exit(main())

"""``python -m hovercraft_sim.graph``: the same as ``hovercraft graph``."""

import sys

from hovercraft_sim.graph import main

sys.exit(main())

"""``python -m hovercraft_sim.commands.graph``: the same as ``hovercraft graph``."""

import sys

from hovercraft_sim.commands.graph import main

sys.exit(main())

#!/usr/bin/env python3
"""Rewrite the shipped worlds (``worlds/*.yaml``, beside this script, or ``--out DIR``) from
their named geometric parameters; ``--previews DIR`` also draws a PNG of each world.

The generator itself, with its parameters and world tables, is
:mod:`hovercraft_sim.world.generator`; this script only runs it.
"""

import sys
from pathlib import Path

if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source tree
    from hovercraft_sim.world.generator import main

    sys.exit(main(default_out=Path(__file__).resolve().parent))

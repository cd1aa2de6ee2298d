"""Long property-based runs of every input parser (the suite runs a quick subset).

Runs the hypothesis tests of the suite with ``HOVERCRAFT_FUZZ_EXAMPLES`` examples each
(default 10,000): damaged bags (overwritten, truncated, swapped and flipped bytes of a
real bag, through the reader, ``bag info`` and ``bag repair``), world documents, world
files, occupancy maps, parameter files, ``hovercraft graph`` flags, the message readers
and canonical CDR.  Prints hypothesis' statistics (examples run per test) and pytest's
verdict: any crash is a failing test with its minimal example.

Usage: ``python bench/fuzz.py [--examples 10000] [-k EXPRESSION]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ["test/test_bag_damage.py::test_fuzzed_bags_read_correctly_or_fail_with_one_line",
         "test/test_bad_input.py", "test/test_cdr.py"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--examples", type=int, default=10_000)
    parser.add_argument("-k", default="fuzz or readers or canonical",
                        help="pytest -k expression (default: the property-based tests)")
    args = parser.parse_args(argv)
    env = dict(os.environ, HOVERCRAFT_FUZZ_EXAMPLES=str(args.examples))
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
           "--hypothesis-show-statistics", "-k", args.k, *TESTS]
    return subprocess.call(cmd, cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main())

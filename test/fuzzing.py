"""How many examples the property-based tests try: a quick subset in the suite, and as
many as ``HOVERCRAFT_FUZZ_EXAMPLES`` says in the benchmark-style run (``bench/fuzz.py``)."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings


def fuzz_settings(quick: int) -> settings:
    """Hypothesis settings: ``quick`` examples, or ``HOVERCRAFT_FUZZ_EXAMPLES`` if set; no
    deadline (speed is for benchmarks), fixtures allowed."""
    examples = int(os.environ.get("HOVERCRAFT_FUZZ_EXAMPLES", quick))
    return settings(max_examples=examples, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture,
                                           HealthCheck.filter_too_much])

"""Environment variables that choose between a few named ways of running, read and checked
in one place (no rclpy: the graph's spawner reads them before it forks)."""

from __future__ import annotations

import os
from collections.abc import Sequence

from hovercraft_autopilot.errors import ParameterError


def env_choice(name: str, choices: Sequence[str],
               error: type[Exception] = ParameterError) -> str:
    """The value of the environment variable ``name``, one of ``choices`` (unset, empty or
    blank: the first); another value raises ``error`` naming the variable, the value and
    the choices in one line."""
    value = os.environ.get(name, "").strip() or choices[0]
    if value not in choices:
        raise error(f"{name}: {value!r} is not one of {', '.join(repr(v) for v in choices)}")
    return value

"""The one way a model kernel is compiled: :func:`kernel`.

A kernel is a plain Python function over floats, ints and NumPy arrays that numba can
compile in nopython mode (no objects, no dataclasses, no exceptions with formatted text).
:func:`kernel` compiles it with ``numba.njit(cache=True)``: machine code on the first call,
kept in numba's cache (``__pycache__`` beside the module, or numba's user-wide cache
directory where that is not writable; ``NUMBA_CACHE_DIR`` overrides both), so later
processes load it instead of compiling.  Without numba (not installed, or
``HOVERCRAFT_NO_JIT=1`` in the environment) the same function runs as plain Python: the
same code, the same floats, only slower, which keeps the model readable and debuggable
line by line.

Compiled kernels use no fast-math: every operation is IEEE-754 double in the order written,
and ``math.exp``, ``math.sin``, ``math.cos`` and ``**`` are the C library's, as in CPython,
so a kernel gives the plain function's floats bit for bit (test/test_golden.py).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:
    if os.environ.get("HOVERCRAFT_NO_JIT", "") not in ("", "0"):
        raise ImportError("HOVERCRAFT_NO_JIT is set")
    import numba
except ImportError:      # plain Python: the same functions, uncompiled
    numba = None

#: whether :func:`kernel` compiles (numba importable and not switched off)
COMPILED = numba is not None


def kernel(function: F) -> F:
    """``function`` compiled by numba (nopython, cached, no fast-math), or itself."""
    if numba is None:
        return function
    return numba.njit(cache=True, nogil=True)(function)

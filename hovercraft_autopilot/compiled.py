"""The one way a model kernel is compiled: :func:`kernel`.

A kernel is a plain Python function over floats, ints and NumPy arrays that numba can
compile in nopython mode (no objects, no dataclasses, no exceptions with formatted text).
:func:`kernel` compiles it with ``numba.njit(cache=True)``: machine code on the first call,
kept in a cache directory, so later processes load it instead of compiling.  numba checks a
cached kernel against its own source file only, not against the files of the kernels it
calls (a flight loop compiled with an old ``saccade_on_flow`` would stay old), so the cache
directory is named by a digest of the source of every module that defines kernels
(:func:`cache_dir`): a change of any kernel compiles them all again, in a directory of
their own.  The directory lies under ``NUMBA_CACHE_DIR`` if set, else under the user's
cache directory (``$XDG_CACHE_HOME`` or ``~/.cache``, then ``saccadic_hovercraft/numba``);
where it cannot be written numba falls back to ``__pycache__`` beside each module.

Without numba (not installed, or
``HOVERCRAFT_NO_JIT=1`` in the environment) the same function runs as plain Python: the
same code, the same floats, only slower, which keeps the model readable and debuggable
line by line.

Compiled kernels use no fast-math: every operation is IEEE-754 double in the order written,
and ``math.exp``, ``math.sin``, ``math.cos`` and ``**`` are the C library's, as in CPython,
so a kernel gives the plain function's floats bit for bit (test/test_golden.py).
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

F = TypeVar("F", bound=Callable)

#: the packages whose modules define kernels
PACKAGES = ("hovercraft_autopilot", "hovercraft_sim")


def cache_dir() -> Path:
    """The directory of the compiled kernels: a digest of every kernel module's source
    (and of numba's and Python's versions) under ``NUMBA_CACHE_DIR`` or the user's cache
    directory."""
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            text = path.read_bytes()
            if b"@kernel" in text:
                digest.update(str(path.relative_to(root)).encode() + b"\0" + text + b"\0")
    digest.update(f"{numba.__version__} {sys.version} {INLINE}".encode())
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"),
        "saccadic_hovercraft", "numba")
    return Path(base) / digest.hexdigest()[:16]


#: whether ``kernel(inline=True)`` inlines (``HOVERCRAFT_NO_INLINE=1``: every kernel is
#: compiled on its own and called, so that each records its signatures, which
#: test/test_fleet.py reads)
INLINE = os.environ.get("HOVERCRAFT_NO_INLINE", "") in ("", "0")

try:
    if os.environ.get("HOVERCRAFT_NO_JIT", "") not in ("", "0"):
        raise ImportError("HOVERCRAFT_NO_JIT is set")
    import numba
    import numba.core.config
except ImportError:      # plain Python: the same functions, uncompiled
    numba = None
else:
    numba.core.config.CACHE_DIR = str(cache_dir())

#: whether :func:`kernel` compiles (numba importable and not switched off)
COMPILED = numba is not None


#: the kernels made with ``borrowed=True`` (test/test_fleet.py checks that none returns an
#: array)
BORROWED: list = []


def kernel(function: F | None = None, *, borrowed: bool = False, inline: bool = False):
    """``function`` compiled by numba (nopython, cached, no fast-math), or itself.

    ``@kernel(borrowed=True)``: a kernel that only borrows the arrays it is given (its
    callers own them for the whole call), makes no array of its own and returns none.
    It is compiled without numba's reference counting (``_nrt=False``): each array it
    receives, slices or passes on costs no atomic increment and decrement of the array's
    count, which in the flight loop's kernels were about 120 a control tick.  The floats
    are the same; a borrowed kernel that allocated an array would not compile, and
    test/test_fleet.py checks that none returns one.

    ``inline=True``: numba writes the kernel into each compiled kernel that calls it
    (``inline="always"``) instead of calling it, which spares passing its arguments (a
    tuple of arrays is seven words an array) at every call; called from Python it is an
    ordinary kernel."""
    if function is None:
        return lambda f: kernel(f, borrowed=borrowed, inline=inline)
    if numba is None:
        compiled = function
    else:
        options = {"inline": "always"} if inline and INLINE else {}
        if borrowed:
            options["_nrt"] = False
        compiled = numba.njit(cache=True, nogil=True, **options)(function)
    if borrowed:
        BORROWED.append(compiled)
    return compiled


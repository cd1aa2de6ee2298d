"""Exception classes shared by every part of the package.

All errors raised on bad input derive from :class:`HovercraftError`, and carry a one-line
message naming the file, field, flag or topic and the bad value.
"""


class HovercraftError(Exception):
    """Root of every error raised by saccadic_hovercraft on bad input or faults."""


class ParameterError(HovercraftError, ValueError):
    """A parameter value is out of its documented range or of the wrong type."""

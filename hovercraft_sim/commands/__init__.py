"""Commands: the user's edge. ``hovercraft`` and its subcommands (``cli``,
``bag_cli``, ``graph/``, and the flags of ``robustness``, ``calibration`` and
``reproduce``), the checks of every flag (``args``): degrees, flags, files,
exit codes. May import every layer below it."""

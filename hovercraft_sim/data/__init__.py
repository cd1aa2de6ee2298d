"""Data: what a flight leaves behind and how it is read: flight -> bag (``recording``),
bag -> autopilot cores (``replay``), bag -> topics (``player``), TF and markers,
plots, the Foxglove layout and the parameter files (``config``). Imports the
simulation cores and the ground floor, never a run, a node or a command."""

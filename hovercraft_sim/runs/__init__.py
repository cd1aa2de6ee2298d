"""Runs and experiments: the batch engine (``batch``, the one place that starts worker
processes), the robustness maps, the calibration and the reproduction of the
paper's section 4 (``reproduce/``). Reducers over many flights; no flags, no ROS.
Imports data, the simulation cores and the ground floor."""

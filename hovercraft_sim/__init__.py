"""Simulated fully actuated hovercraft: one folder per layer (docs/architecture.md), each
importing only the layers below it:

* ``errors``, ``world/`` (corridors, ray casting), ``bag/`` (the MCAP format): the ground floor;
* ``sim/``: the dynamics of Eq. 1, the eye, one flight, the fleet engine (no ROS);
* ``data/``: recording, replay, the player, plots, parameter files;
* ``runs/``: the batch engine, robustness maps, calibration, the reproduction (no ROS);
* ``nodes/``: the simulator, recorder, player and live-view ROS 2 nodes;
* ``commands/``: ``hovercraft`` and its subcommands, ``hovercraft graph``.
"""

"""Simulation cores: the craft's dynamics, its eye, its disturbances (``disturbances``: a
craft that is not ideal, every departure off by default; ``disturbed``: their kernels), one
flight (``fly()``), the failure
kinds, the simulator's parameter schema, and the fleet engine (``fleet/``, the compiled
flight loop of ``fly()`` for many crafts at once). Plain Python, no ROS; imports only the
ground floor (``world/``, ``bag/``, ``errors``) and the autopilot cores."""

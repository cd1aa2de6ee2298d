"""What makes realtime ticks late: the simulator's tick compute time and its GC pauses.

Builds the simulator node of the Fig. 3b start (bend45, 4.6 m, 0.35 m, 75 deg) in this
process, steps it tick by tick as realtime mode does (publishing included, no subscriber),
and reports the distribution of the wall time of one tick and every garbage collection
(generation, pause).  Run it as it is and under ``chrt -f 10`` (SCHED_FIFO) on a loaded
machine: the difference is what the scheduler costs a tick.

Usage: ``python bench/bench_tick_jitter.py [--ticks 3000]`` (or ``chrt -f 10 python ...``).
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import sys
import time
from typing import Any


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=3000)
    args = parser.parse_args(argv)
    import rclpy

    from hovercraft_autopilot.thrusters import Command
    from hovercraft_sim.nodes.simulator_node import SimulatorNode

    rclpy.init(args=["--ros-args", "-p", "world:=bend45", "-p", "start_x:=4.6", "-p",
                     "start_psi:=1.309", "-p", "mode:=lockstep", "-p", "paused:=true"])
    node = SimulatorNode()
    pauses: list[tuple[int, float]] = []
    started = [0.0]

    def on_gc(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            started[0] = time.perf_counter()
        else:
            pauses.append((info["generation"], time.perf_counter() - started[0]))

    gc.callbacks.append(on_gc)
    ticks = []
    for _ in range(args.ticks):
        t = time.perf_counter()
        node._step(Command(0.1, 0.0, 0.0), None)
        ticks.append(time.perf_counter() - t)
        if node.outcome is not None:
            break
    gc.callbacks.remove(on_gc)
    ticks.sort()
    policy = "SCHED_FIFO" if os.sched_getscheduler(0) == os.SCHED_FIFO else "SCHED_OTHER"
    print(f"{policy}, load average {os.getloadavg()[0]:.2f}: {len(ticks)} ticks, median "
          f"{statistics.median(ticks) * 1e3:.2f} ms, 99th percentile "
          f"{ticks[int(0.99 * len(ticks))] * 1e3:.2f} ms, worst {ticks[-1] * 1e3:.2f} ms")
    for generation in (0, 1, 2):
        p = [d for g, d in pauses if g == generation]
        print(f"GC generation {generation}: {len(p)} collections"
              + (f", longest {max(p) * 1e3:.2f} ms, total {sum(p) * 1e3:.1f} ms" if p else ""))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

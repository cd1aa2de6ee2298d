"""Benchmark of the bag tooling: recorder throughput, bag size, replay timing.

* throughput: a publisher in this process sends ``sensor_msgs/Imu`` CDR (the graph's QoS:
  reliable, volatile, keep last 10) at a fixed rate for ``--seconds`` to the ``recorder``
  node in its own process; the recorded count is compared with the published count; the
  rate is raised until messages go missing.  The highest rate with nothing missing is the
  sustained throughput;
* size: ``hovercraft graph --mode lockstep`` flies a straight 40 m corridor for ``--minute``
  simulated seconds with its recorder (the default): the .mcap size per simulated minute,
  and messages per simulated second;
* replay timing: that bag is played by the ``player`` node at rate 1 into subscribers in
  this process; for every topic, each inter-message spacing received is compared with the
  recorded one: median and worst absolute deviation (and the 99th percentile).

Usage: ``python bench/bench_bags.py [--seconds 2] [--repeats 3] [--minute 60] [--replay 20]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import rclpy
import yaml
from rclpy.experimental import EventsExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu

from hovercraft_autopilot.messages import imu_msg
from hovercraft_sim.bag.reader import BagReader
from hovercraft_sim.bag.schema import message_class
from hovercraft_sim.commands.graph import reserve_domain, ros_environment
from hovercraft_sim.data.player import spacing_errors
from hovercraft_sim.errors import BagError

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


@contextlib.contextmanager
def ros_node(domain: int, name: str) -> Iterator[tuple[rclpy.node.Node, EventsExecutor]]:
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=domain)
    node = rclpy.create_node(name, context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


def throughput_once(rate: float, seconds: float, work: Path) -> tuple[int, int]:
    """(published, recorded) at ``rate`` messages per second for ``seconds``."""
    bag = Path(tempfile.mkdtemp(prefix=f"throughput_{int(rate)}_", dir=work)) / "bag"
    with reserve_domain(None) as domain, ros_node(domain, "bench_publisher") as (node, _ex):
        env = ros_environment(domain, work)
        log = open(bag.parent / "recorder.log", "wb")  # noqa: SIM115
        proc = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.nodes.recorder_node", "--ros-args",
             "-p", f"output:={bag}", "-p", "topics:=[/bench/imu]"],
            env=env, stdout=log, stderr=subprocess.STDOUT)
        pub = node.create_publisher(Imu, "/bench/imu", 10)
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() < 1:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError("the recorder did not subscribe: "
                                   f"{(bag.parent / 'recorder.log').read_text()}")
            time.sleep(0.05)
        time.sleep(0.5)
        data = serialize_message(imu_msg(1, 0.1, 0.0))
        n = round(rate * seconds)
        t0 = time.perf_counter()
        for i in range(n):
            due = t0 + i / rate
            while time.perf_counter() < due:
                pass
            pub.publish(data)
        time.sleep(1.0)
        proc.send_signal(2)
        proc.wait(60)
        log.close()
    return n, BagReader(bag).message_count


RATES = (2_000, 4_000, 6_000, 8_000, 10_000, 12_000, 15_000, 20_000, 30_000, 40_000)


def bench_throughput(seconds: float, work: Path) -> float:
    """The highest rate of :data:`RATES` recorded without a drop (the ladder stops at the
    first rate that loses messages)."""
    best = 0.0
    for rate in RATES:
        published, recorded = throughput_once(rate, seconds, work)
        print(f"  {rate:>6} msg/s: published {published}, recorded {recorded}", flush=True)
        if recorded != published:
            break
        best = rate
    return best


def bench_size(minute: float, work: Path) -> tuple[Path, dict]:
    world = work / "straight.yaml"
    world.write_text(yaml.safe_dump({
        "name": "straight_1", "description": "straight corridor for the benchmark",
        "bounds": [0.0, -1.0, 10.0, 41.0],
        "walls": [{"points": [[4.0, 40.0], [4.0, 0.0], [5.0, 0.0], [5.0, 40.0]]}],
        "exits": [[[4.0, 39.5], [5.0, 39.5]]], "corridor_axis_deg": 90.0}))
    out = work / "graph"
    run = subprocess.run(
        [sys.executable, "-m", "hovercraft_sim.commands.graph", "--world", str(world), "--start",
         "4.5,0.35,90", "--mode", "lockstep", "--duration", str(minute), "--out", str(out)],
        capture_output=True, text=True, timeout=1200)
    (bag,) = [p for p in out.iterdir() if (p / "metadata.yaml").is_file()]
    reader = BagReader(bag)
    size = sum(f.stat().st_size for f in reader.files)
    simulated = reader.duration_ns / 1e9
    raw = sum(len(d) for *_, d in reader.raw_messages())
    return bag, {"simulated_s": simulated, "bytes": size, "messages": reader.message_count,
                 "bytes_per_minute": size * 60.0 / simulated,
                 "cdr_bytes_per_minute": raw * 60.0 / simulated,
                 "messages_per_s": reader.message_count / simulated,
                 "graph": run.stderr.strip().splitlines()[-1:] if run.stderr else []}


def bench_replay(bag: Path, seconds: float, work: Path) -> dict:
    reader = BagReader(bag)
    # Topics whose type has no Python class here (tf2_msgs/msg/TFMessage is not among the
    # ROS wheels on PyPI) are left out: the player does not play them either.
    classes: dict[str, type] = {}
    for topic, info in reader.topics.items():
        with contextlib.suppress(BagError):
            classes[topic] = message_class(info.msg_type)
    got: dict[str, list[float]] = {t: [] for t in classes}
    with reserve_domain(None) as domain, ros_node(domain, "bench_subscriber") as (node, ex):
        for topic, info in reader.topics.items():
            if topic not in classes:
                continue
            qos = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=(DurabilityPolicy.TRANSIENT_LOCAL
                                         if info.qos.durability == "transient_local"
                                         else DurabilityPolicy.VOLATILE))
            node.create_subscription(
                classes[topic], topic,
                lambda _d, t=topic: got[t].append(time.monotonic()), qos, raw=True)
        end_ns = reader.start_ns + round(seconds * 1e9)
        # Play a copy cut to the first ``seconds`` (rate 1).
        cut = work / "replay_cut"
        from hovercraft_sim.bag.writer import BagWriter

        with BagWriter(cut, overwrite=True) as writer:
            for topic in classes:
                info = reader.topics[topic]
                writer.add_topic(topic, info.msg_type, info.qos)
            for topic, log_ns, pub_ns, data in reader.raw_messages(list(classes),
                                                                   end_ns=end_ns):
                writer.write(topic, data, log_ns, pub_ns)
        proc = subprocess.Popen(
            [sys.executable, "-m", "hovercraft_sim.nodes.player_node", "--ros-args",
             "-p", f"bag:={cut}", "-p", "wait_for_subscribers:=30.0"],
            env=ros_environment(domain, work), stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        while proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        output = proc.communicate()[0]
    played = BagReader(cut)
    errors: list[float] = []
    missing = 0
    for topic in played.topics:
        recorded = [log for _t, log, _p, _d in played.raw_messages([topic])]
        received = got[topic]
        if len(received) != len(recorded):
            missing += len(recorded) - len(received)
            continue
        errors += [abs(e) for e in spacing_errors(recorded, received)]
    errors.sort()
    return {"messages": played.message_count, "missing": missing,
            "median_ms": statistics.median(errors) * 1e3,
            "p99_ms": errors[int(0.99 * (len(errors) - 1))] * 1e3,
            "worst_ms": errors[-1] * 1e3, "player": output.strip().splitlines()[-1:]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="per throughput step [s]")
    parser.add_argument("--minute", type=float, default=60.0, help="simulated flight [s]")
    parser.add_argument("--replay", type=float, default=20.0, help="replayed span [s]")
    parser.add_argument("--repeats", type=int, default=3, help="throughput ladders to run")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="bench-bags-") as tmp:
        work = Path(tmp)
        print("recorder throughput (sensor_msgs/Imu, 330 B of CDR):", flush=True)
        bests = [bench_throughput(args.seconds, work) for _ in range(args.repeats)]
        print(f"  sustained without a drop: median {statistics.median(bests):.0f} msg/s "
              f"(runs: {', '.join(f'{b:.0f}' for b in bests)})")
        bag, size = bench_size(args.minute, work)
        print(f"graph bag: {size['bytes'] / 1e6:.2f} MB for {size['simulated_s']:.1f} s "
              f"simulated = {size['bytes_per_minute'] / 1e6:.2f} MB per simulated minute "
              f"({size['cdr_bytes_per_minute'] / 1e6:.2f} MB of CDR before compression; "
              f"{size['messages_per_s']:.0f} messages per simulated second) {size['graph']}")
        replay = bench_replay(bag, args.replay, work)
        print(f"replay of {replay['messages']} messages ({args.replay:g} s, rate 1): spacing "
              f"deviation median {replay['median_ms']:.3f} ms, p99 {replay['p99_ms']:.2f} ms, "
              f"worst {replay['worst_ms']:.2f} ms; {replay['missing']} missing "
              f"{replay['player']}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

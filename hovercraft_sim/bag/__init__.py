"""rosbag2-compatible bag directories in MCAP: writer, reader and repair of cut files.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap`` and ``metadata.yaml`` (rosbag2
metadata version 9, ROS 2 Jazzy).  The files open in ``ros2 bag info/play``
(rosbag2_storage_mcap), in Foxglove and in the pure-Python ``rosbags`` reader:

- header profile ``ros2``; one Schema per message type, encoding ``ros2msg``, whose text is the
  installed ``share/<pkg>/msg/<Type>.msg`` followed by every dependency once, assembled the way
  rosbag2_storage_mcap does it (see :func:`message_definition`);
- one Channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML
  string) and ``topic_type_hash`` (``RIHS01_...`` or empty);
- chunk-level compression (zstd, else lz4, else none), message indexes, chunk indexes,
  statistics and a summary, and a ``rosbag2`` Metadata record with key ``serialized_metadata``.

All times are integer nanoseconds [ns].  ``log_time`` is the receive (recording) time and must
be >= 1 and non-decreasing within a file; ``publish_time`` is the send time.

Message objects are serialized with ``rclpy.serialization.serialize_message`` and read back with
``deserialize_message``; the padding of every CDR stream written is zeroed
(:mod:`hovercraft_sim.bag.cdr`), so that the same flight always writes the same bytes.  rclpy
is imported on first use only, so the bytes paths
(:meth:`BagWriter.write` with CDR bytes, :meth:`BagReader.raw_messages`, :func:`repair`) work
without it.  No ROS graph is started.

One concern per module, each importing only those listed before it:

- :mod:`~hovercraft_sim.bag.well_known`: the format's identifiers (constants only);
- :mod:`~hovercraft_sim.bag.yaml_layout`: YAML as rosbag2 (yaml-cpp) writes it;
- :mod:`~hovercraft_sim.bag.qos`: :class:`QosSpec` and the ``offered_qos_profiles`` strings;
- :mod:`~hovercraft_sim.bag.schema`: schema texts, type hashes, message classes;
- :mod:`~hovercraft_sim.bag.cdr`: rclpy's (de)serialisation and canonical CDR bytes;
- :mod:`~hovercraft_sim.bag.tf_message`: tf2_msgs/msg/TFMessage in CDR (no tf2_msgs);
- :mod:`~hovercraft_sim.bag.integrity`: checked chunks and summaries, the resync scan;
- :mod:`~hovercraft_sim.bag.files`: locating a bag's files, opening checked summaries;
- :mod:`~hovercraft_sim.bag.metadata`: metadata.yaml;
- :mod:`~hovercraft_sim.bag.mcap_file`: one MCAP file being written (writer and repair);
- :mod:`~hovercraft_sim.bag.writer`, :mod:`~hovercraft_sim.bag.reader`: :class:`BagWriter`,
  :class:`BagReader`;
- :mod:`~hovercraft_sim.bag.salvage`: :func:`repair_bag` of cut or damaged files.

The package is the storage format and nothing above it.  What uses bags lives beside it in
``hovercraft_sim``: ``recording`` (a flight to a bag), ``replay`` (a bag to the autopilot),
``player`` (a bag published on a ROS graph, paced by log time) and ``bag_cli`` (the
``hovercraft bag`` subcommands).  They are tools, not parts of the format: the player starts
rclpy and publishes, and ``bag_cli`` draws on replay, recording and the plots, which all
import this package; inside it they would make the format depend on its own users.
"""

from hovercraft_sim.bag.metadata import compute_metadata
from hovercraft_sim.bag.qos import QosSpec
from hovercraft_sim.bag.reader import BagReader, TopicInfo
from hovercraft_sim.bag.salvage import FileRepair, RepairResult, repair, repair_bag
from hovercraft_sim.bag.schema import FALLBACK_DEFINITIONS, message_definition, type_hash
from hovercraft_sim.bag.writer import BagWriter
from hovercraft_sim.errors import BagError

__all__ = [
    "FALLBACK_DEFINITIONS",
    "BagError",
    "BagReader",
    "BagWriter",
    "FileRepair",
    "QosSpec",
    "RepairResult",
    "TopicInfo",
    "compute_metadata",
    "message_definition",
    "repair",
    "repair_bag",
    "type_hash",
]

"""Identifiers of the bag format that the writer, the reader and repair share (constants only).

What rosbag2 Jazzy (rosbag2_storage_mcap) writes and expects; see docs/bags.md.
"""

from __future__ import annotations

#: rosbag2 metadata.yaml version written (ROS 2 Jazzy).
METADATA_VERSION = 9
#: ``ros_distro`` of metadata.yaml and of the ``rosbag2`` Metadata record.
ROS_DISTRO = "jazzy"
#: ``storage_identifier`` of metadata.yaml.
STORAGE_IDENTIFIER = "mcap"
#: Name of the metadata file of a bag directory.
METADATA_FILE = "metadata.yaml"
#: MCAP header profile.
PROFILE = "ros2"
#: MCAP schema encoding: ``.msg`` text with its dependencies.
SCHEMA_ENCODING = "ros2msg"
#: MCAP channel message encoding.
MESSAGE_ENCODING = "cdr"
#: Compression names accepted by :class:`hovercraft_sim.bag.writer.BagWriter`, in order of
#: preference.
COMPRESSIONS = ("zstd", "lz4", "none")
#: The 8 bytes an MCAP file starts and ends with.
MAGIC = b"\x89MCAP0\r\n"
#: Largest time an MCAP record holds [ns] (uint64).
MAX_TIME_NS = 2**64 - 1

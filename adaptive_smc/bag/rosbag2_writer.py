"""``rosbags``' rosbag2 writer, with the metadata rosbag2 itself writes.

``rosbags`` (0.11) writes ``ros_distro: rosbags`` into ``metadata.yaml`` and into the MCAP
file's ``rosbag2`` metadata record, where rosbag2 writes the ROS distribution it ran on
(``rosbag2_storage/src/rosbag2_storage/yaml.hpp``, key ``ros_distro``). Our bags are ROS 2 Jazzy
bags (Jazzy message definitions, type hashes, rosbag2 version 9), so :class:`Rosbag2Writer`
writes ``ros_distro: jazzy`` in both places; everything else is rosbags' output unchanged.
Offered QoS profiles are the caller's, per connection (``add_connection``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.storage_mcap import McapWriter

ROS_DISTRO = "jazzy"
INFINITE = QosTime(sec=9223372036, nsec=854775807)
"""RMW's infinite duration as rosbag2 writes it in metadata.yaml."""
_ROSBAGS_DISTRO = "ros_distro: rosbags"


def with_ros_distro(metadata_yaml: str) -> str:
    """``metadata_yaml`` (rosbags' text) with :data:`ROS_DISTRO` as the distribution."""
    return metadata_yaml.replace(_ROSBAGS_DISTRO, f"ros_distro: {ROS_DISTRO}")


class Rosbag2McapWriter(McapWriter):
    """rosbags' MCAP storage writer whose ``rosbag2`` metadata record names the distribution."""

    def close(self, version: int, metadata: str) -> None:
        super().close(version, with_ros_distro(metadata))


class Rosbag2Writer(Writer):
    """``rosbags.rosbag2.Writer`` (MCAP) writing the distribution name (module docstring)."""

    STORAGE_PLUGINS: ClassVar[Mapping[StoragePlugin, type[McapWriter]]] = {
        StoragePlugin.MCAP: Rosbag2McapWriter}

    def close(self) -> None:
        super().close()
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(with_ros_distro(self.metapath.read_text("utf8")), "utf8")
        tmp.replace(self.metapath)


def offered_qos(*, reliable: bool = True, transient_local: bool = False,
                depth: int = 10) -> Qos:
    """One publisher's QoS as rosbag2 stores it in ``offered_qos_profiles`` (keep-last
    ``depth``; deadline, lifespan and lease infinite; liveliness automatic)."""
    return Qos(history=QosHistory.KEEP_LAST, depth=depth,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=(QosDurability.TRANSIENT_LOCAL if transient_local
                           else QosDurability.VOLATILE),
               deadline=INFINITE, lifespan=INFINITE, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=INFINITE, avoid_ros_namespace_conventions=False)

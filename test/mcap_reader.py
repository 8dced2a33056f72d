"""An independent reader of our bags: the ``mcap`` library with ``mcap-ros2-support``'s decoder
(it decodes with the schema text stored in the file), none of rosbags' or our code."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def decoded_messages(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """(log time [ns], decoded message) per topic, in log-time order, of the bag directory's
    one ``.mcap`` file."""
    (path,) = Path(bag).glob("*.mcap")
    out: dict[str, list[tuple[int, object]]] = {}
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out

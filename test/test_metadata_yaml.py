"""adaptive_smc.bag.metadata_yaml renders what ruamel.yaml (rosbags' YAML) renders, or refuses."""

from __future__ import annotations

from io import StringIO

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from adaptive_smc.bag.metadata_yaml import UnsupportedTreeError, dump

identifiers = st.from_regex(r"[a-z_/][a-z0-9_/.\-]{0,90}", fullmatch=True)
scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**63, 2**64), st.just(""),
                    identifiers)
trees = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, min_size=1, max_size=4),
                            st.dictionaries(st.from_regex(r"[a-z_][a-z0-9_]{0,30}",
                                                          fullmatch=True),
                                            inner, min_size=1, max_size=5)),
    max_leaves=30)


def ruamel(tree: object) -> str:
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    stream = StringIO()
    yaml.dump(tree, stream)
    return stream.getvalue()


@settings(max_examples=150)
@given(st.one_of(st.dictionaries(st.from_regex(r"[a-z_][a-z0-9_]{0,30}", fullmatch=True),
                                 trees, min_size=1, max_size=6),
                 st.lists(trees, min_size=1, max_size=4)))
def test_same_text_as_ruamel_or_refused(tree):
    """Every tree is either rendered exactly as ruamel renders it or refused (then the writer
    uses ruamel): never a different text. Long values cross column 80 (folding rule)."""
    try:
        text = dump(tree)
    except UnsupportedTreeError:
        return
    assert text == ruamel(tree)


@pytest.mark.parametrize("value", ["true", "No", "null", "12", "1.5", "a b", "x: y", "-a",
                                   1.5, [], {}])
def test_values_yaml_could_misread_are_refused(value):
    with pytest.raises(UnsupportedTreeError):
        dump({"key": value})


def test_a_rosbag2_topic_entry_renders_like_ruamel():
    """The shape rosbags writes per topic, with the 71-character type hash that ruamel moves
    onto a line of its own."""
    entry = {"topics_with_message_count": [{"message_count": 8000, "topic_metadata": {
        "name": "/odom", "type": "nav_msgs/msg/Odometry", "serialization_format": "cdr",
        "offered_qos_profiles": [{"depth": 5, "history": "keep_last",
                                  "deadline": {"sec": 9223372036, "nsec": 854775807},
                                  "avoid_ros_namespace_conventions": False}],
        "type_description_hash": "RIHS01_" + "3c" * 32}}], "custom_data": None,
        "compression_format": ""}
    assert dump(entry) == ruamel(entry)
    assert "type_description_hash: \n      RIHS01_" in dump(entry)

"""rosbag2 I/O: vectorised CDR vs rosbags, write -> read round trips, bag discovery, errors."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

import adaptive_smc.bag.writer as bag_writer
from adaptive_smc.bag import (
    FLIGHT_TOPICS,
    BagError,
    Diagnostic,
    list_bags,
    read_diagnostics,
    read_flight_bag,
    write_flight_bag,
)
from adaptive_smc.bag.diagnostics import serialize_diagnostic
from adaptive_smc.bag.rosbag2_writer import Rosbag2Writer, with_ros_distro
from adaptive_smc.bag.topics import (
    DIAGNOSTICS_MSGTYPE,
    DIAGNOSTICS_TOPIC,
    INFO_TOPIC,
    ODOM,
    STAMP_FIELD,
    TYPESTORE,
    TopicSpec,
)
from adaptive_smc.bag.writer import topic_values
from adaptive_smc.cdr import FixedLayout
from adaptive_smc.flight_record import SERIES_SHAPES, FlightRecord

SPEC = {spec.topic: spec for spec in FLIGHT_TOPICS}
SCENE_TOPICS = {"/tf": "tf2_msgs/msg/TFMessage",
                "/scene/markers": "visualization_msgs/msg/MarkerArray",
                "/scene/static": "visualization_msgs/msg/MarkerArray"}
FAST = settings(max_examples=25, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

# --------------------------------------------------------------------------- strategies


frame_ids = st.text(st.characters(exclude_categories=("Cs",), exclude_characters="\x00"),
                    max_size=12)


@st.composite
def layout_and_values(draw: st.DrawFn, msgtype: str, strings: tuple[str, ...]):
    """A layout with random string values, and random bits for every numeric leaf of n rows."""
    layout = FixedLayout(TYPESTORE, msgtype, {path: draw(frame_ids) for path in strings})
    n = draw(st.integers(1, 4))
    values = {}
    for leaf in layout.leaves:
        shape = (n, leaf.count) if leaf.count > 1 else (n,)
        raw = draw(st.binary(min_size=leaf.dtype.itemsize * int(np.prod(shape)),
                             max_size=leaf.dtype.itemsize * int(np.prod(shape))))
        array = np.frombuffer(raw, dtype=np.uint8 if leaf.dtype == bool else leaf.dtype)
        array = (array % 2).astype(bool) if leaf.dtype == bool else array.copy()
        if leaf.dtype.kind == "f":
            array[np.isnan(array)] = np.nan  # one NaN bit pattern, whatever the FPU does
        values[leaf.path] = array.reshape(shape)
    return layout, n, values


def string_fields(msgtype: str, prefix: str = "") -> tuple[str, ...]:
    """Dotted paths of the string fields of a (string-only-variable) message type."""
    out: tuple[str, ...] = ()
    for name, (kind, detail) in TYPESTORE.fielddefs[msgtype][1]:
        if kind.name == "NAME":
            out += string_fields(detail, f"{prefix}{name}.")
        elif kind.name == "BASE" and detail[0] == "string":
            out += (prefix + name,)
    return out


@st.composite
def records(draw: st.DrawFn, max_rows: int = 12) -> FlightRecord:
    n = draw(st.integers(0, max_rows))
    start = draw(st.integers(-1, 2 * 10**18))  # up to year 2033; builtin_interfaces/Time: 2038
    steps = draw(st.lists(st.integers(1, 10**10), min_size=n, max_size=n))
    stamps = start + np.cumsum(np.asarray(steps, dtype=np.int64))
    names = draw(st.lists(st.sampled_from(sorted(SERIES_SHAPES)), unique=True))
    element = st.floats(allow_nan=True, allow_infinity=True)
    series = {name: np.asarray(draw(st.lists(element, min_size=n * int(np.prod(shape)),
                                             max_size=n * int(np.prod(shape)))),
                               dtype=np.float64).reshape(n, *shape)
              for name in names for shape in [SERIES_SHAPES[name]]}
    meta = draw(st.dictionaries(st.text(max_size=5),
                                st.one_of(st.integers(-10, 10), st.text(max_size=5),
                                          st.lists(st.floats(allow_nan=False), max_size=3)),
                                max_size=3))
    return FlightRecord(name=draw(st.text(max_size=20)), case=draw(st.text(max_size=8)),
                        formulation=draw(st.sampled_from(["paper", "cascaded", ""])),
                        seed=draw(st.integers(-1, 2**31)), stamp_ns=stamps, series=series,
                        meta=meta)


def full_record(n: int = 50, seed: int = 0) -> FlightRecord:
    rng = np.random.default_rng(seed)
    return FlightRecord(name="case3_wall_adaptive/flight03", case="case3_wall_adaptive",
                        formulation="paper", seed=3,
                        stamp_ns=1_000_000_000 + np.arange(n, dtype=np.int64) * 10_000_000,
                        series={k: rng.normal(size=(n, *s)) for k, s in SERIES_SHAPES.items()},
                        meta={"vehicle": "x500", "rate_hz": 100})


def assert_records_equal(got: FlightRecord, want: FlightRecord) -> None:
    assert got.header() == want.header()
    assert got.stamp_ns.dtype == np.int64
    np.testing.assert_array_equal(got.stamp_ns, want.stamp_ns)
    assert sorted(got.series) == sorted(want.series)
    for name, values in want.series.items():
        assert np.array_equal(got.series[name], values, equal_nan=True), name


# --------------------------------------------------------------------------- CDR encoding

# The flight message types, plus types with other primitives and alignments (uint8, float32,
# uint32 after a float, fixed arrays) to exercise the layout mechanism beyond float64.
CDR_TYPES = sorted({spec.msgtype for spec in FLIGHT_TOPICS} | {
    "sensor_msgs/msg/Range", "sensor_msgs/msg/Imu", "sensor_msgs/msg/Temperature",
    "geometry_msgs/msg/Inertia", "builtin_interfaces/msg/Duration", "std_msgs/msg/ColorRGBA",
    "sensor_msgs/msg/NavSatStatus", "std_msgs/msg/Bool", "std_msgs/msg/Int64"})


@pytest.mark.parametrize("msgtype", CDR_TYPES)
@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_vectorised_encoding_equals_rosbags_serializer(msgtype: str, data: st.DataObject):
    layout, n, values = data.draw(layout_and_values(msgtype, string_fields(msgtype)))
    encoded = layout.encode(n, values)
    assert encoded.shape == (n, layout.size)
    for i in range(n):
        obj = layout.message({path: column[i] for path, column in values.items()})
        expected = bytes(TYPESTORE.serialize_cdr(obj, msgtype))
        assert encoded[i].tobytes() == expected
        # and rosbags' decoder reads every field back
        back = TYPESTORE.deserialize_cdr(expected, msgtype)
        for leaf in layout.leaves:
            value = back
            for part in leaf.path.split("."):
                value = getattr(value, part)
            np.testing.assert_array_equal(np.asarray(value, dtype=leaf.dtype),
                                          values[leaf.path][i])


@pytest.mark.parametrize("msgtype", CDR_TYPES)
@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_one_message_packer_equals_rosbags_serializer(msgtype: str, data: st.DataObject):
    layout, _, values = data.draw(layout_and_values(msgtype, string_fields(msgtype)))
    # Any subset of the leaves, in serialisation order; the others stay zero.
    chosen = [leaf for leaf in layout.leaves if data.draw(st.booleans())]
    packer = layout.packer([leaf.path for leaf in chosen])
    numbers = [x.item() for leaf in chosen for x in np.atleast_1d(values[leaf.path][0])]
    assert packer.count == len(numbers)
    obj = layout.message({leaf.path: values[leaf.path][0] for leaf in chosen})
    assert packer.pack(*numbers) == bytes(TYPESTORE.serialize_cdr(obj, msgtype))


def test_packer_takes_sub_messages_and_refuses_misuse():
    wrench = SPEC["/cmd/wrench"].layout
    packer = wrench.packer(["header.stamp", "wrench"])  # sec, nanosec, force xyz, torque xyz
    data = packer.pack(7, 8, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    back = TYPESTORE.deserialize_cdr(data, wrench.msgtype)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (7, 8)
    assert back.header.frame_id == "base_link"  # the fixed string, between the two runs
    assert (back.wrench.force.z, back.wrench.torque.x) == (3.0, 4.0)
    with pytest.raises(ValueError, match="serialisation order"):
        wrench.packer(["wrench", "header.stamp"])
    with pytest.raises(ValueError, match="serialisation order"):
        wrench.packer(["wrench.force", "wrench.force.x"])
    with pytest.raises(KeyError, match="no numeric field"):
        wrench.packer(["header.frame_id"])
    import struct
    with pytest.raises(struct.error, match="8 values expected, got 7"):
        packer.pack(7, 8, 1.0, 2.0, 3.0, 4.0, 5.0)
    with pytest.raises(struct.error):
        packer.pack(2**31, 8, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)  # sec is an int32


@pytest.mark.parametrize("topic", list(SPEC))
@FAST
@given(record=records(max_rows=5))
def test_topic_messages_equal_rosbags_serializer(topic: str, record: FlightRecord):
    spec = SPEC[topic]
    values = topic_values(spec, record)
    encoded = spec.layout.encode(len(record), values)
    for i in range(len(record)):
        obj = spec.layout.message({path: column[i] for path, column in values.items()})
        assert encoded[i].tobytes() == bytes(TYPESTORE.serialize_cdr(obj, spec.msgtype))


def test_layout_sizes_and_encapsulation():
    # Odometry: header(stamp 8 + "world" 4+6) + "base_link" 4+10 -> 34, pad to 40, 2x(7+36 or
    # 6+36) doubles = 40 + 8*(43+42) = 720 bytes, + 4-byte encapsulation header.
    assert ODOM.layout.size == 724
    assert SPEC["/cmd/attitude"].layout.size == 4 + 24 + 32
    row = ODOM.layout.encode(1, {})[0].tobytes()
    assert row[:4] == b"\x00\x01\x00\x00"
    assert row[12:16] == (6).to_bytes(4, "little") and row[16:22] == b"world\x00"


def test_layout_rejects_variable_size_types():
    with pytest.raises(ValueError, match="needs a fixed length"):
        FixedLayout(TYPESTORE, "geometry_msgs/msg/Polygon", {})
    with pytest.raises(ValueError, match="only sequences of messages"):
        FixedLayout(TYPESTORE, "std_msgs/msg/Float64MultiArray", {},
                    {"layout.dim": 0, "data": 3})
    with pytest.raises(ValueError, match="no string or sequence field"):
        FixedLayout(TYPESTORE, "geometry_msgs/msg/Polygon", {}, {"points": 1, "pts": 2})
    with pytest.raises(ValueError, match="needs a fixed value"):
        FixedLayout(TYPESTORE, "std_msgs/msg/Header", {})
    with pytest.raises(ValueError, match="no string or sequence field"):
        FixedLayout(TYPESTORE, "geometry_msgs/msg/PointStamped",
                    {"header.frame_id": "a", "child_frame_id": "b"})
    with pytest.raises(ValueError, match="columns"):
        ODOM.layout.encode(2, {"pose.pose.position": np.zeros((2, 4))})


# --------------------------------------------------------------------------- round trips


@FAST
@given(record=records())
def test_write_read_round_trip(record: FlightRecord):
    with tempfile.TemporaryDirectory() as tmp:
        path = write_flight_bag(Path(tmp) / "bags" / "flight", record)
        assert path == Path(tmp) / "bags" / "flight"
        assert_records_equal(read_flight_bag(path), record)


def test_round_trip_full_record_and_storage_file_path(tmp_path: Path):
    record = full_record()
    record.series["force_body_n"][3] = np.nan
    bag = write_flight_bag(tmp_path / "b", record)
    assert_records_equal(read_flight_bag(bag / "b.mcap"), record)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]  # no .partial left


def test_fast_writes_give_the_bytes_rosbags_writes(tmp_path: Path, monkeypatch):
    """Rosbag2Writer.write_many, its vectorised MCAP records and its metadata text without
    ruamel are a speed-up only: the same flight written through rosbags' own per-message path,
    rosbags' own add_connection and close (ruamel's YAML; then the distribution replaced, as
    rosbag2 writes it) gives identical files (a long record, so that chunks are closed
    mid-bag too)."""
    record = full_record(n=3000)
    fast = write_flight_bag(tmp_path / "fast", record)

    def one_by_one(self, connections, which, timestamps, data):
        for k, timestamp in enumerate(timestamps.tolist()):
            Writer.write(self, connections[which[k]], timestamp, data[k])

    def rosbags_close(self):
        Writer.close(self)
        self.metapath.write_text(with_ros_distro(self.metapath.read_text()))

    monkeypatch.setattr(Rosbag2Writer, "write_many", one_by_one)
    monkeypatch.setattr(Rosbag2Writer, "add_connection", Writer.add_connection)
    monkeypatch.setattr(Rosbag2Writer, "close", rosbags_close)
    slow = write_flight_bag(tmp_path / "slow", record)
    assert (fast / "fast.mcap").stat().st_size > 2**20  # more than one chunk
    # the file's name is in its rosbag2 metadata record (same length: no offset moves)
    assert ((fast / "fast.mcap").read_bytes().replace(b"fast.mcap", b"slow.mcap")
            == (slow / "slow.mcap").read_bytes())
    assert ((fast / "metadata.yaml").read_text().replace("fast", "slow")
            == (slow / "metadata.yaml").read_text())


def test_bag_is_standard_mcap_with_frames_and_stamps(tmp_path: Path):
    record = full_record(n=20)
    diagnostics = [(record.stamp_ns[5], 1, "controller", "saturated", {"u": 1.5})]
    bag = write_flight_bag(tmp_path / "flight", record, diagnostics=diagnostics)
    metadata = (bag / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in metadata
    assert (bag / "flight.mcap").is_file()

    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == {**{s.topic: s.msgtype for s in FLIGHT_TOPICS},
                          INFO_TOPIC: "std_msgs/msg/String",
                          DIAGNOSTICS_TOPIC: DIAGNOSTICS_MSGTYPE, **SCENE_TOPICS}
        log_times, frames = [], {}
        for conn, log_time, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            log_times.append(log_time)
            if conn.topic == INFO_TOPIC:
                assert json.loads(msg.data)["name"] == record.name
                assert log_time == record.stamp_ns[0]
                continue
            if conn.topic in SCENE_TOPICS:  # no header: test_scene_bag.py
                continue
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == log_time
            frames[conn.topic] = msg.header.frame_id
            if conn.topic == ODOM.topic:
                assert msg.child_frame_id == "base_link"
                i = int(np.searchsorted(record.stamp_ns, log_time))
                q = msg.pose.pose.orientation
                np.testing.assert_array_equal([q.w, q.x, q.y, q.z],
                                              record.series["orientation_wxyz"][i])
                assert not msg.pose.covariance.any()
    assert log_times == sorted(log_times)
    scene = 2 * len(record) + 2 + 1  # /tf twice per row, markers at 10 Hz (0.1 s of rows), static
    assert len(log_times) == 1 + 7 * len(record) + 1 + scene
    assert frames.pop("/cmd/wrench") == "base_link"
    assert frames.pop(DIAGNOSTICS_TOPIC) == ""
    assert set(frames.values()) == {"world"}


def test_partial_record_writes_only_its_topics(tmp_path: Path):
    record = full_record(n=10)
    record.series = {k: record.series[k] for k in ("position_m", "attitude_reference_wxyz")}
    bag = write_flight_bag(tmp_path / "b", record)
    with AnyReader([bag]) as reader:
        topics = {c.topic for c in reader.connections}
    assert topics == {INFO_TOPIC, "/odom", "/cmd/attitude", "/controller/reference"}
    assert_records_equal(read_flight_bag(bag), record)


def test_diagnostics_round_trip(tmp_path: Path):
    record = full_record(n=5)
    entries = [(record.stamp_ns[4], 2, "b", "late", {"k": "v"}),
               (record.stamp_ns[1], 0, "a", "ok", {})]
    bag = write_flight_bag(tmp_path / "b", record, diagnostics=entries)
    got = read_diagnostics(bag)
    assert got == [Diagnostic(*entries[1]), Diagnostic(*entries[0])]  # log-time order
    assert read_diagnostics(write_flight_bag(tmp_path / "c", record)) == []


# --------------------------------------------------------------------------- foreign bags


def _write_foreign(path: Path, storage: StoragePlugin,
                   messages: list[tuple[str, str, int, object]]) -> Path:
    """A bag written message by message with rosbags' serializer, like ``ros2 bag record``."""
    with Writer(path, version=8, storage_plugin=storage) as writer:
        conns: dict[str, object] = {}
        for topic, msgtype, log_time, obj in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            writer.write(conns[topic], log_time, TYPESTORE.serialize_cdr(obj, msgtype))
    return path


def _foreign_message(spec: TopicSpec, stamp: int, values: dict[str, np.ndarray]) -> object:
    frames = {path: f"uav1/{frame}_other" for path, frame in spec.strings.items()}
    return FixedLayout(TYPESTORE, spec.msgtype, frames).message(
        {STAMP_FIELD: divmod(stamp, 10**9), **values})


def test_reads_ros2_bag_record_style_sqlite_bag(tmp_path: Path):
    stamps = [1_700_000_000_000_000_000 + k * 10_000_000 for k in (2, 0, 1)]  # not in order
    rng = np.random.default_rng(1)
    odom = [rng.normal(size=13) for _ in stamps]
    wrench = rng.normal(size=6)
    messages = [("/uav1/odom", ODOM.msgtype, 5 + i, _foreign_message(ODOM, stamp, {
        "pose.pose.position": o[:3], "pose.pose.orientation": o[3:7],
        "twist.twist.linear": o[7:10], "twist.twist.angular": o[10:]}))
        for i, (stamp, o) in enumerate(zip(stamps, odom, strict=True))]
    cmd = SPEC["/cmd/wrench"]
    messages += [  # answers the middle sample only; a second one answers no sample
        ("/uav1/cmd/wrench", cmd.msgtype, 9, _foreign_message(
            cmd, stamps[2], {"wrench.force": wrench[:3], "wrench.torque": wrench[3:]})),
        ("/uav1/cmd/wrench", cmd.msgtype, 10, _foreign_message(cmd, stamps[2] + 1, {})),
        ("/uav1/vehicle/odom", ODOM.msgtype, 11, _foreign_message(ODOM, 1, {})),
    ]
    bag = _write_foreign(tmp_path / "real_flight", StoragePlugin.SQLITE3, messages)
    record = read_flight_bag(bag)
    assert (record.name, record.case, record.formulation, record.seed) == (
        "real_flight", "", "", -1)
    assert record.stamp_ns.tolist() == sorted(stamps)
    order = np.argsort(stamps)
    np.testing.assert_array_equal(record.series["position_m"],
                                  np.asarray(odom)[order, :3])
    np.testing.assert_array_equal(record.series["orientation_wxyz"],
                                  np.asarray(odom)[order][:, [6, 3, 4, 5]])
    force = record.series["force_body_n"]
    assert np.isnan(force[[0, 2]]).all()
    np.testing.assert_array_equal(force[1], wrench[:3])
    assert sorted(record.series) == sorted(
        ["position_m", "orientation_wxyz", "velocity_body_mps", "angular_velocity_body_radps",
         "force_body_n", "torque_body_nm"])


def test_attitude_reference_falls_back_to_reference_pose(tmp_path: Path):
    spec = SPEC["/controller/reference"]
    quat_xyzw = [0.0, 0.0, 0.6, 0.8]
    bag = _write_foreign(tmp_path / "b", StoragePlugin.MCAP, [
        ("/odom", ODOM.msgtype, 7, _foreign_message(ODOM, 7, {})),
        (spec.topic, spec.msgtype, 7, _foreign_message(spec, 7, {"pose.orientation": quat_xyzw})),
    ])
    record = read_flight_bag(bag)
    np.testing.assert_array_equal(record.series["attitude_reference_wxyz"], [[0.8, 0, 0, 0.6]])


# --------------------------------------------------------------------------- errors


def test_missing_odom_is_named(tmp_path: Path):
    cmd = SPEC["/cmd/wrench"]
    bag = _write_foreign(tmp_path / "b", StoragePlugin.MCAP,
                         [(cmd.topic, cmd.msgtype, 1, _foreign_message(cmd, 1, {}))])
    with pytest.raises(BagError, match=r"missing topic '/odom'.*nav_msgs/msg/Odometry"):
        read_flight_bag(bag)


def test_wrong_type_and_ambiguous_topics(tmp_path: Path):
    pose = SPEC["/controller/reference"]
    wrong = _write_foreign(tmp_path / "wrong", StoragePlugin.MCAP,
                           [("/odom", pose.msgtype, 1, _foreign_message(pose, 1, {}))])
    with pytest.raises(BagError, match="expected type nav_msgs/msg/Odometry"):
        read_flight_bag(wrong)
    ambiguous = _write_foreign(tmp_path / "amb", StoragePlugin.MCAP, [
        (topic, ODOM.msgtype, 1, _foreign_message(ODOM, 1, {}))
        for topic in ("/a/odom", "/b/odom")])
    with pytest.raises(BagError, match="ambiguous"):
        read_flight_bag(ambiguous)


def test_not_a_bag(tmp_path: Path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "file.txt").write_text("x")
    for path in (tmp_path / "empty", tmp_path / "file.txt", tmp_path / "nope"):
        with pytest.raises(BagError, match=str(path)) as info:
            read_flight_bag(path)
        assert "metadata.yaml" in str(info.value)
        assert isinstance(info.value, ValueError)


def test_overwrite_refused_then_allowed(tmp_path: Path):
    path = write_flight_bag(tmp_path / "b", full_record(n=5, seed=0))
    with pytest.raises(BagError, match="already exists"):
        write_flight_bag(path, full_record(n=5, seed=1))
    newer = full_record(n=7, seed=2)
    write_flight_bag(path, newer, overwrite=True)
    assert_records_equal(read_flight_bag(path), newer)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]


def test_interrupted_write_leaves_no_bag(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    old = full_record(n=5)
    path = write_flight_bag(tmp_path / "b", old)

    class FailingWriter(Rosbag2Writer):
        def write_many(self, connections, which, timestamps, data):
            keep = int(np.searchsorted(timestamps, old.stamp_ns[2], side="right"))
            super().write_many(connections, which[:keep], timestamps[:keep], data[:keep])
            raise OSError("disk full")

    monkeypatch.setattr(bag_writer, "Rosbag2Writer", FailingWriter)
    with pytest.raises(OSError, match="disk full"):
        write_flight_bag(tmp_path / "c", old)
    with pytest.raises(OSError, match="disk full"):
        write_flight_bag(path, full_record(n=5, seed=9), overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]
    assert_records_equal(read_flight_bag(path), old)


def test_invalid_stamps_refused(tmp_path: Path):
    record = full_record(n=3)
    record.stamp_ns[2] = record.stamp_ns[1]
    with pytest.raises(BagError, match="strictly increasing"):
        write_flight_bag(tmp_path / "b", record)
    with pytest.raises(BagError, match="diagnostics stamps"):
        write_flight_bag(tmp_path / "b", full_record(n=3), diagnostics=[(-1, 0, "a", "", {})])
    assert not (tmp_path / "b").exists()


# --------------------------------------------------------------------------- discovery


def test_list_bags(tmp_path: Path):
    record = full_record(n=2)
    root = tmp_path / "bags"
    made = [write_flight_bag(root / case / flight, record)
            for case in ("case2", "case1") for flight in ("f02", "f01")]
    (root / "case1" / "f03.partial" / "f03").mkdir(parents=True)  # unfinished write
    (root / "case1" / "f03.partial" / "f03" / "metadata.yaml").write_text("{}")
    expected = sorted(made)
    assert list_bags(root) == expected
    assert list_bags([made[0] / "f02.mcap", root, str(made[1])]) == [
        made[0], *[b for b in expected if b != made[0]]]
    assert list_bags(made[2]) == [made[2]]
    with pytest.raises(BagError, match="unfinished"):
        read_flight_bag(root / "case1" / "f03.partial" / "f03")
    (tmp_path / "none").mkdir()
    with pytest.raises(BagError, match="contains no rosbag2 bag"):
        list_bags([tmp_path / "none"])
    with pytest.raises(BagError, match="no such file"):
        list_bags([tmp_path / "missing"])


def test_serialize_diagnostic_is_a_diagnostic_array():
    raw = serialize_diagnostic((3_000_000_001, 1, "n", "m", {"a": 2}))
    msg = TYPESTORE.deserialize_cdr(raw, DIAGNOSTICS_MSGTYPE)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 1)
    assert [(kv.key, kv.value) for kv in msg.status[0].values] == [("a", "2")]

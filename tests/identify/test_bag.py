"""ROS 2 bags as recordings: the same recording written as a bag (sqlite3 and mcap) reads back as its CSV does,
and a bag without the mapped topics or joints is one clear line."""

import numpy as np
import pytest

from bistiff.errors import ConfigError
from bistiff.identify.bag import bag_mapping, read_bag
from tests.helpers.recordings import record, robot

MAPPING = {"joint_states": "/joint_states", "columns": {"q1": "link1", "q2": "link2", "theta1": "motor1",
                                                         "theta2": "motor2"},
           "motor_commands": "/motor_commands", "clutch_commands": "/clutch_commands"}


def write_bag(rec, path, storage="sqlite3", skip=()):
    """The recording as a bag: JointState per sample, the motor and clutch commands at each sample."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    JointState, Header, Time = (ts.types[k] for k in ("sensor_msgs/msg/JointState", "std_msgs/msg/Header",
                                                       "builtin_interfaces/msg/Time"))
    Float64MultiArray, MultiArrayLayout = ts.types["std_msgs/msg/Float64MultiArray"], ts.types[
        "std_msgs/msg/MultiArrayLayout"]
    String = ts.types["std_msgs/msg/String"]
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {topic: w.add_connection(topic, typ.__msgtype__, typestore=ts) for topic, typ in (
            ("/joint_states", JointState), ("/motor_commands", Float64MultiArray), ("/clutch_commands", String))
            if topic not in skip}
        for k in range(rec.samples):
            stamp = int(round(rec.t[k] * 1e9))
            time = Time(sec=stamp // 10**9, nanosec=stamp % 10**9)
            if "/motor_commands" in conns:
                msg = Float64MultiArray(layout=MultiArrayLayout(dim=[], data_offset=0), data=rec.u[k].copy())
                w.write(conns["/motor_commands"], stamp, ts.serialize_cdr(msg, msg.__msgtype__))
            if "/clutch_commands" in conns and (k == 0 or rec.modes[k] != rec.modes[k - 1]):
                msg = String(data=rec.modes[k].name)
                w.write(conns["/clutch_commands"], stamp, ts.serialize_cdr(msg, msg.__msgtype__))
            names = ["link1", "link2", "motor1", "motor2"]
            pos = np.array([rec.measured[c][k] for c in ("q1", "q2", "theta1", "theta2")])
            msg = JointState(header=Header(stamp=time, frame_id=""), name=names, position=pos,
                             velocity=np.zeros(0), effort=np.zeros(0))
            w.write(conns["/joint_states"], stamp, ts.serialize_cdr(msg, msg.__msgtype__))


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_bag_reads_as_its_recording(tmp_path, storage):
    rec = record(robot(), duration=0.1)
    write_bag(rec, tmp_path / "bag", storage)
    got = read_bag(tmp_path / "bag", 2, bag_mapping(MAPPING, 2))
    np.testing.assert_allclose(got.t, rec.t, atol=1e-9)
    assert got.modes == rec.modes
    np.testing.assert_array_equal(got.u, rec.u)
    for c in ("q1", "q2", "theta1", "theta2"):
        np.testing.assert_array_equal(got.measured[c], rec.measured[c])


def test_a_bag_without_the_mapped_topics_or_joints(tmp_path):
    rec = record(robot(), duration=0.02)
    write_bag(rec, tmp_path / "bag", skip=("/clutch_commands",))
    with pytest.raises(ConfigError, match=r"^bag: no topic /clutch_commands in the bag \(its topics: "):
        read_bag(tmp_path / "bag", 2, bag_mapping(MAPPING, 2))
    write_bag(rec, tmp_path / "bag2")
    wrong = {**MAPPING, "columns": {"q1": "elbow"}}
    with pytest.raises(ConfigError, match="message 1 has no joint 'elbow' \\(column q1; its joints: link1"):
        read_bag(tmp_path / "bag2", 2, bag_mapping(wrong, 2))
    with pytest.raises(ConfigError, match="identify.bag.columns.q3: not a measured column of a 2-joint robot"):
        bag_mapping({**MAPPING, "columns": {"q3": "x"}}, 2)


def test_identify_reads_a_bag(tmp_path):
    """The [identify.bag] table reaches the reader: `bistiff identify` on a bag."""
    import json

    from bistiff.cli import main

    write_bag(record(robot(mass=(1.05, 0.97)), duration=0.5, noise=1e-4), tmp_path / "run1")
    cols = ", ".join(f'{k} = "{v}"' for k, v in MAPPING["columns"].items())
    (tmp_path / "exp.toml").write_text(
        '[robot]\npreset = "paper"\n[actuator]\nkind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\n'
        '[problem]\nt_f = 0.2\nmodes = ["SEA-DEC", "DEC-SEA"]\n'
        '[identify]\nrecordings = ["run1"]\nfree = ["mass"]\nnoise = {q = 1e-4, theta = 1e-4}\n'
        f'[identify.bag]\njoint_states = "/joint_states"\ncolumns = {{{cols}}}\n'
        'motor_commands = "/motor_commands"\nclutch_commands = "/clutch_commands"\n')
    assert main(["identify", str(tmp_path / "exp.toml"), "--out", str(tmp_path / "out")]) == 0
    s = json.loads((tmp_path / "out" / "identification.json").read_text())
    assert s["estimates"]["mass"] == pytest.approx([5.25, 4.462], rel=1e-2)

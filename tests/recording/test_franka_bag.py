"""A franka_ros system's recording (FrankaState in a ROS 1 or ROS 2 bag) read as our states."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.interfaces import Nodetype
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys.store import Typestore

from tankguard.analysis.recording_summary import summarize
from tankguard.cli.parser import main as tankguard_main
from tankguard.protocol.codec import decode
from tankguard.protocol.messages import RobotMode, RobotState
from tankguard.recording import MissingDataError
from tankguard.recording.franka_bag import FRANKA_STATE, franka_typestore, read_recording

_TOPIC = "/franka_state_controller/franka_states"
_TICKS = 50


def _message(store: Typestore, typename: str, given: dict[str, Any]) -> Any:
    """A message of typename: the given fields (case-insensitive), zeros elsewhere."""
    values: dict[str, Any] = {}
    for name, desc in store.fielddefs[typename][1]:
        if name.lower() in given:
            values[name] = given[name.lower()]
        elif desc[0] == Nodetype.NAME:
            values[name] = _message(store, desc[1], given.get(f"{name.lower()}.", {}))
        elif desc[0] == Nodetype.ARRAY:
            values[name] = np.zeros(desc[1][1])
        elif desc[1][0] == "bool":
            values[name] = False
        elif desc[1][0] == "string":
            values[name] = ""
        else:
            values[name] = 0
    return store.types[typename](**values)


def _state(store: Typestore, i: int) -> Any:
    pose = np.eye(4)
    pose[:3, 3] = (0.3 + 0.001 * i, 0.0, 0.5)
    return _message(
        store,
        FRANKA_STATE,
        {
            "header": _message(
                store,
                "std_msgs/msg/Header",
                {
                    "stamp": _message(
                        store,
                        "builtin_interfaces/msg/Time",
                        {"sec": 100, "nanosec": i * 33_000_000},
                    )
                },
            ),
            "q": np.full(7, 0.01 * i),
            "tau_j": np.arange(7.0),
            "o_t_ee": pose.reshape(16, order="F"),
            "tau_ext_hat_filtered": np.full(7, 0.5),
            "joint_contact": np.eye(7)[0] * (i > 40),
            "robot_mode": int(RobotMode.MOVE if i < 45 else RobotMode.REFLEX),
            "current_errors": _message(store, "franka_msgs/msg/Errors", {"joint_reflex": i >= 45}),
        },
    )


def _ros1_bag(path: Path) -> Path:
    store = franka_typestore(ros2=False)
    with Ros1Writer(path) as writer:
        connection = writer.add_connection(_TOPIC, FRANKA_STATE, typestore=store)
        for i in range(_TICKS):
            data = store.serialize_ros1(_state(store, i), FRANKA_STATE)
            writer.write(connection, 100 * 10**9 + i * 33_000_000, data)
    return path


def _ros2_bag(path: Path) -> Path:
    store = franka_typestore(ros2=True)
    with Ros2Writer(path, version=8) as writer:
        connection = writer.add_connection(_TOPIC, FRANKA_STATE, typestore=store)
        for i in range(_TICKS):
            data = store.serialize_cdr(_state(store, i), FRANKA_STATE)
            writer.write(connection, 100 * 10**9 + i * 33_000_000, data)
    return path


@pytest.fixture(params=["ros1", "ros2"])
def bag(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    if request.param == "ros1":
        return _ros1_bag(tmp_path / "franka.bag")
    return _ros2_bag(tmp_path / "franka_ros2")


def test_a_bags_franka_states_read_as_robot_states(bag: Path) -> None:
    messages = list(read_recording(bag))
    assert len(messages) == _TICKS
    states = [decode(m.payload, RobotState) for m in messages]
    assert [s.seq for s in states] == list(range(_TICKS))
    assert states[1].time - states[0].time == 33_000_000  # header.stamp
    np.testing.assert_allclose(states[10].q, 0.1)
    np.testing.assert_allclose(states[10].tau_j, np.arange(7.0))
    assert states[10].t_world_ee()[0, 3] == pytest.approx(0.31)
    assert states[49].mode is RobotMode.REFLEX
    assert states[49].current_errors.joint_reflex
    assert states[41].joint_contact[0] == 1.0


def test_info_and_report_take_a_bag(bag: Path, tmp_path: Path) -> None:
    summary = summarize(bag)
    assert summary.states.count == _TICKS
    assert summary.errors_seen == {"joint_reflex"}
    out = tmp_path / "report"
    assert tankguard_main(["report", str(bag), "-o", str(out)]) == 0
    page = (out / "index.html").read_text()
    assert "no sim world truth" in page
    figures = {"torques.png", "joints.png", "tcp.png", "pre_impact.png"}
    assert {p.name for p in out.glob("*.png")} == figures


def test_a_bag_without_franka_states_is_named(tmp_path: Path) -> None:
    store = franka_typestore(ros2=False)
    path = tmp_path / "other.bag"
    with Ros1Writer(path) as writer:
        connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        writer.write(
            connection,
            1,
            store.serialize_ros1(store.types["std_msgs/msg/String"]("hi"), "std_msgs/msg/String"),
        )
    with pytest.raises(
        MissingDataError, match=r"no franka_msgs/msg/FrankaState in .*std_msgs/msg/String"
    ):
        list(read_recording(path))


def test_a_damaged_bag_is_one_named_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "broken.bag"
    path.write_bytes(_ros1_bag(tmp_path / "whole.bag").read_bytes()[:100])
    assert tankguard_main(["report", str(path), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "NotBagError" in err
    assert "Traceback" not in err

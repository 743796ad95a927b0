"""The shipped Foxglove layout: the file is what the code builds, every panel is one Foxglove's
SDK knows, and every message path it names is a field of a topic the stack publishes."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from tankguard.control.guarded import GuardedController
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.protocol.codec import message_definition
from tankguard.protocol.robot import Q_START
from tankguard.recording import read_messages
from tankguard.services.foxglove_layout import LAYOUT_PATH, layout_json
from tankguard.services.live_view import events_log_topic, human_topic, plan_topic, urdf_uri
from tankguard.services.plan_overlay import OVERLAY_SCHEMA
from tankguard.sim_robot.config import SimConfig
from tankguard.workflows.batch import run_in_process
from tests.support.plans import synthetic_plan

_ROOT = Path(__file__).resolve().parents[2]
_PANELS = {"ThreeDee", "Plot", "StateTransitions", "Log"}
_PATH = re.compile(r'^"(?P<topic>[^"]+)"\.(?P<field>\w+)(\[(?P<index>\d+)\])?$')
_FIELD = re.compile(r"^(?P<type>[\w/]+)(\[(?P<size>\d*)\])?\s+(?P<name>\w+)(\s|$)")


def _layout() -> dict[str, object]:
    return dict(json.loads((_ROOT / LAYOUT_PATH).read_text(encoding="utf-8")))


def _panels(node: object) -> Iterator[dict[str, object]]:
    if isinstance(node, dict):
        if node.get("type") == "panel":
            yield node
        for value in node.values():
            yield from _panels(value)
    elif isinstance(node, list):
        for value in node:
            yield from _panels(value)


def _paths(panel: dict[str, object]) -> list[str]:
    config = panel["config"]
    assert isinstance(config, dict)
    return [str(series["value"]) for series in config.get("paths", [])]


def _fields(typename: str) -> dict[str, int | None]:
    """A message type's fields and their array sizes (None: not an array)."""
    fields: dict[str, int | None] = {}
    for line in message_definition(typename).splitlines():
        match = _FIELD.match(line.split("#", 1)[0].strip())
        if match and "=" not in line.split("#", 1)[0]:
            size = match["size"]
            fields[match["name"]] = int(size) if size else None
    return fields


@pytest.fixture(scope="module")
def published(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """The topics of a recorded monitor-only run (states, commands, tanks, safety events) and
    their types."""
    model = RobotModel()
    task = default_task(model=model)
    plan = synthetic_plan(task.duration, task_hash=task.content_hash, centre=Q_START, swing=0.0)
    path = tmp_path_factory.mktemp("layout") / "monitor.mcap"
    monitor = GuardedController(plan, task, None, model, react=False)
    run_in_process(monitor, SimConfig(seed=0, world=task.environment), path, ticks=300)
    return {m.topic: m.typename for m in read_messages(path)}


def test_the_shipped_layout_is_the_one_the_code_builds() -> None:
    assert (_ROOT / LAYOUT_PATH).read_text(encoding="utf-8") == layout_json(), (
        f"regenerate it: tankguard view --write-layout {LAYOUT_PATH}"
    )


def test_every_panel_is_a_known_one_and_the_robot_comes_from_the_views_assets() -> None:
    panels = list(_panels(_layout()["content"]))
    assert {str(p["panelType"]) for p in panels} == _PANELS
    scene = next(p for p in panels if p["panelType"] == "ThreeDee")
    config = scene["config"]
    assert isinstance(config, dict)
    urdf = config["layers"]["panda"]
    assert (urdf["layerId"], urdf["sourceType"], urdf["url"]) == (
        "foxglove.Urdf",
        "url",
        urdf_uri(),
    )
    assert urdf["controlMode"] == "transforms"
    assert config["topics"] == {human_topic("panda"): {"visible": True}}  # the view's own


def test_every_path_is_a_field_of_a_topic_the_stack_publishes(published: dict[str, str]) -> None:
    panels = list(_panels(_layout()["content"]))
    paths = [path for panel in panels for path in _paths(panel)]
    assert len(paths) > 40
    for path in paths:
        match = _PATH.match(path)
        assert match, path
        if match["topic"] == plan_topic("panda"):  # the view's own JSON, from the plan
            _assert_an_overlay_field(path, match["field"], match["index"])
            continue
        assert match["topic"] in published, (path, sorted(published))
        fields = _fields(published[match["topic"]])
        assert match["field"] in fields, (path, sorted(fields))
        size = fields[match["field"]]
        if match["index"] is not None:
            assert size is not None, path
            assert int(match["index"]) < size, path
    assert any(plan_topic("panda") in path for path in paths)
    log = next(p for p in panels if p["panelType"] == "Log")
    assert log["config"] == {"topicToRender": events_log_topic("panda")}


def _assert_an_overlay_field(path: str, field: str, index: str | None) -> None:
    properties = OVERLAY_SCHEMA["properties"]
    assert isinstance(properties, dict)
    assert field in properties, (path, sorted(properties))
    if index is not None:
        assert properties[field]["type"] == "array", path
        assert int(index) < properties[field]["maxItems"], path

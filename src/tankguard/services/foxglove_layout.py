"""The Foxglove layout shipped as docs/foxglove/tankguard.json, built with foxglove-sdk's typed
layout classes (so every panel and setting it names is one Foxglove's SDK knows).

Four columns: the robot in 3D (the URDF from the live view's assets, posed by its transforms),
with the plan's frames and the sim's human;
the tanks' energies and, below, their bounds; the measured q against the plan's q*, the
commanded torque, and its task-based, task-free and reaction parts (the view's plan overlay); the
robot's contact and collision flags and its mode, and the safety events as a log. A topic is
named as the stack publishes it (keys under tankguard/<name>/, and the live view's own), in
Foxglove's message-path syntax with the topic quoted, as a topic without a leading slash must be.
"""

from __future__ import annotations

import json
from typing import Final

import foxglove.layouts as fl

from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.robot import NUM_JOINTS
from tankguard.services.live_view import (
    WORLD_FRAME,
    events_log_topic,
    human_topic,
    plan_topic,
    urdf_uri,
)

__all__ = ["LAYOUT_PATH", "layout_json", "tankguard_layout"]

LAYOUT_PATH: Final = "docs/foxglove/tankguard.json"
_COLORS: Final = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")


def _path(topic: str, field: str) -> str:
    return f'"{topic}".{field}'


_STYLES: Final = ("solid", "dashed", "dotted")


def _joint_plot(title: str, *sources: tuple[str, str]) -> fl.PlotPanel:
    """One series per joint and (topic, field), a joint's series in its own colour, each
    source in its own line style."""
    series = [
        fl.PlotSeries(
            value=_path(topic, f"{field}[{j}]"),
            label=f"{field} {j + 1}",
            color=_COLORS[j],
            line_style=_STYLES[k],
        )
        for k, (topic, field) in enumerate(sources)
        for j in range(NUM_JOINTS)
    ]
    return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series))


def _flags(keys: RobotKeys) -> fl.StateTransitionsPanel:
    series = [
        fl.StateTransitionsSeries(value=_path(keys.state, "robot_mode"), label="robot mode"),
        *(
            fl.StateTransitionsSeries(
                value=_path(keys.state, f"joint_contact[{j}]"), label=f"contact {j + 1}"
            )
            for j in range(NUM_JOINTS)
        ),
        *(
            fl.StateTransitionsSeries(
                value=_path(keys.state, f"joint_collision[{j}]"), label=f"collision {j + 1}"
            )
            for j in range(NUM_JOINTS)
        ),
        fl.StateTransitionsSeries(value=_path(keys.tank_state, "mode"), label="tanks' mode"),
    ]
    return fl.StateTransitionsPanel(
        title="the robot's flags and the tanks' mode",
        config=fl.StateTransitionsConfig(paths=series),
    )


def _scene(robot_name: str) -> fl.ThreeDeePanel:
    """The URDF posed by the transforms (live_view.transforms_topic), which Foxglove takes in
    without a setting of their own; the frames among them the plan's TCP and its virtual frame
    (plan_overlay); the sim's human body part and its force (live_view.human_topic)."""
    return fl.ThreeDeePanel(
        title="the Panda, the plan's frames and the human",
        config=fl.ThreeDeeConfig(
            follow_tf=WORLD_FRAME,
            topics={human_topic(robot_name): fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
            layers={
                "grid": fl.BaseRendererGridLayerSettings(layer_id="foxglove.Grid"),
                "panda": fl.BaseRendererUrdfLayerSettings(
                    layer_id="foxglove.Urdf",
                    label="Panda",
                    source_type="url",
                    url=urdf_uri(),
                    control_mode="transforms",
                ),
            },
        ),
    )


def _column(*panels: fl.BasePanel) -> fl.SplitContainer:
    return fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in panels])


def tankguard_layout(robot_name: str = DEFAULT_ROBOT_NAME) -> fl.Layout:
    """The layout for the robot called robot_name."""
    keys = RobotKeys(robot_name)
    plan = plan_topic(robot_name)
    log = fl.LogPanel(
        title="safety events", config=fl.LogConfig(topic_to_render=events_log_topic(robot_name))
    )
    columns: list[fl.BasePanel | fl.SplitContainer] = [
        _scene(robot_name),
        _column(
            _joint_plot("tank energy [J]", (keys.tank_state, "energy")),
            _joint_plot("tank bounds [J]", (keys.tank_state, "lower"), (keys.tank_state, "upper")),
        ),
        _column(
            _joint_plot("q measured, q* dashed [rad]", (keys.state, "q"), (plan, "q_star")),
            _joint_plot("commanded torque tau_d [N m]", (keys.command, "tau_d")),
            _joint_plot(
                "tau_TB, tau_TF dashed, the reaction dotted [N m]",
                (plan, "tau_task_based"),
                (plan, "tau_task_free"),
                (plan, "tau_reaction"),
            ),
        ),
        _column(_flags(keys), log),
    ]
    return fl.Layout(
        content=fl.SplitContainer(direction="row", items=[fl.SplitItem(content=c) for c in columns])
    )


def layout_json(robot_name: str = DEFAULT_ROBOT_NAME) -> str:
    """The layout as the shipped file holds it: indented JSON, one newline at the end."""
    return json.dumps(json.loads(tankguard_layout(robot_name).to_json()), indent=2) + "\n"

"""The secure profile's access control: what each role may say and hear on the zenoh network.

The robot-server is the hub every other service connects to, so its policy is the network's:
zenoh checks each message entering from a client (ingress) and leaving to one (egress) against
rules whose subjects are certificates' common names, and denies whatever no rule allows. The
hub's own session is not a subject: it alone puts states (the loop's and the record's bundles),
the recorded commands, the sim's truth, gripper states and command errors, and answers the
queries.

- controller: puts the loop's commands and its tanks and safety events, calls the robot's and
  the hand's queries, subscribes to the loop's states, command errors and the hand's state,
  holds its liveliness and lease tokens.
- recorder: subscribes to everything under tankguard/** (and announces itself), which the
  loop's own keys (a verbatim @loop chunk) are not; it can put nothing.
- replay: puts only under the robot name it is given, never the live robot's.
- monitor: watches liveliness tokens (the launcher waiting for its services).
"""

from __future__ import annotations

from typing import Final

from tankguard.protocol.certificate_files import ServiceRole
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.keys import ROOT, RobotKeys

__all__ = ["DEFAULT_REPLAY_ROBOT", "access_control"]

# The robot name a replay publishes under in a secure network (never the live robot's).
DEFAULT_REPLAY_ROBOT: Final = "replay"

_Rule = dict[str, object]


def _rule(rule_id: str, flow: str, messages: list[str], keys: list[str]) -> _Rule:
    return {
        "id": rule_id,
        "messages": messages,
        "flows": [flow],
        "permission": "allow",
        "key_exprs": keys,
    }


def _rules(robot: RobotKeys, replay: RobotKeys) -> dict[ServiceRole, list[_Rule]]:
    base = robot.all.removesuffix("/**")
    hand_queries = f"{base}/gripper/srv/**"
    controller_hears = [robot.loop_state, f"{base}/events/**", robot.gripper_state]
    watch = [
        _rule(
            "watch-declare",
            "ingress",
            ["declare_liveliness_subscriber", "liveliness_query"],
            [f"{ROOT}/**"],
        ),
        _rule("watch-hear", "egress", ["liveliness_token", "reply"], [f"{ROOT}/**"]),
    ]
    return {
        ServiceRole.CONTROLLER: [
            _rule("controller-put", "ingress", ["put"], [robot.loop_command, f"{base}/safety/**"]),
            _rule("controller-query", "ingress", ["query"], [f"{base}/srv/**", hand_queries]),
            _rule("controller-reply", "egress", ["reply"], [f"{base}/srv/**", hand_queries]),
            _rule("controller-subscribe", "ingress", ["declare_subscriber"], controller_hears),
            _rule("controller-hear", "egress", ["put"], controller_hears),
            # What the hub serves and hears, announced to the controller: without them its
            # session would not know where its commands and queries go.
            _rule(
                "controller-routes",
                "egress",
                ["declare_subscriber", "declare_queryable"],
                [robot.loop_command, f"{base}/safety/**", f"{base}/srv/**", hand_queries],
            ),
            _rule(
                "controller-tokens",
                "ingress",
                ["liveliness_token"],
                [robot.alive("controller"), f"{robot.lease_prefix}/*"],
            ),
        ],
        ServiceRole.RECORDER: [
            _rule("recorder-subscribe", "ingress", ["declare_subscriber"], [f"{ROOT}/**"]),
            _rule("recorder-hear", "egress", ["put"], [f"{ROOT}/**"]),
            _rule("recorder-token", "ingress", ["liveliness_token"], [f"{ROOT}/*/alive/recorder"]),
        ],
        ServiceRole.REPLAY: [
            _rule("replay-put", "ingress", ["put"], [replay.all]),
            _rule("replay-token", "ingress", ["liveliness_token"], [replay.alive("replay")]),
            *watch,
        ],
        ServiceRole.MONITOR: watch,
    }


def access_control(robot_name: str, replay_robot: str = DEFAULT_REPLAY_ROBOT) -> dict[str, object]:
    """The hub's access_control configuration (zenoh's schema), default deny."""
    if replay_robot == robot_name:
        raise ConfigError(
            f"zenoh.secure.replay_robot {replay_robot!r} is the live robot's name: a replay "
            "must publish under another (e.g. 'replay')"
        )
    by_role = _rules(RobotKeys(robot_name), RobotKeys(replay_robot))
    rules: list[_Rule] = []
    policies: list[dict[str, object]] = []
    for role, role_rules in by_role.items():
        named = [{**rule, "id": f"{role}-{rule['id']}"} for rule in role_rules]
        rules += named
        policies.append({"rules": [rule["id"] for rule in named], "subjects": [str(role)]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [{"id": str(role), "cert_common_names": [str(role)]} for role in by_role],
        "policies": policies,
    }

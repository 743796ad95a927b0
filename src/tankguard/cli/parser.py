"""`tankguard`: one console script for every service and tool.

Each subcommand builds its service's typed config (defaults, then the TOML file's table, then
the flags) and calls the service's main(config). Errors of ours end with one line naming the
error, never a traceback.

Building the parser imports no service: a subcommand imports its implementation (MuJoCo,
pinocchio, CasADi, zenoh, matplotlib) only when it runs, so `--help` and the light tools start
fast.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from tankguard.backends.kind import BackendKind
from tankguard.cli import commands as tools
from tankguard.control.law_name import LawName
from tankguard.protocol.access_policy import DEFAULT_REPLAY_ROBOT
from tankguard.protocol.certificate_files import ServiceRole
from tankguard.protocol.errors import EXPECTED_ERRORS, report_error
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME
from tankguard.protocol.toml_config import load_table
from tankguard.protocol.validation import ValidationError, construct, reject_unknown, string
from tankguard.protocol.validation import table as validated_table
from tankguard.services.timing import TimingMode

if TYPE_CHECKING:
    from tankguard.protocol.transport import Role, SecureConfig, TransportConfig

__all__ = ["build_parser", "main"]

_ZENOH_KEYS = {"config_file", "connect", "listen", "secure"}
_SECURE_KEYS = {"directory", "replay_robot"}


_Run = Callable[[argparse.Namespace], int]


@dataclasses.dataclass(frozen=True)
class _LazyCommand:
    """A run function named "module:function", imported only when its subcommand runs."""

    target: str

    def __call__(self, args: argparse.Namespace) -> int:
        module, _, name = self.target.partition(":")
        run: _Run = getattr(importlib.import_module(module), name)
        return run(args)


class _ExactParser(argparse.ArgumentParser):
    """Flags by their full names only: `--robot` (the backend) never passes for `--robot-name`."""

    def __init__(self, prog: str | None = None, description: str | None = None) -> None:
        # What build_parser and add_parser (as parser_class, given a help) pass.
        super().__init__(prog=prog, description=description, allow_abbrev=False)


def _add_common(parser: argparse.ArgumentParser, *, robot: bool = True) -> None:
    parser.add_argument("--config", type=Path, help="tankguard TOML file (one table per service)")
    if robot:
        parser.add_argument(
            "--robot-name", help="the robot's name: keys under tankguard/NAME/ (default: panda)"
        )
    zenoh = parser.add_argument_group("zenoh")
    zenoh.add_argument("--zenoh-config", type=Path, help="zenoh JSON5 configuration file")
    zenoh.add_argument("--connect", action="append", default=[], help="endpoint to connect to")
    zenoh.add_argument("--listen", action="append", default=[], help="endpoint to listen on")
    zenoh.add_argument(
        "--secure",
        type=Path,
        metavar="DIR",
        help="mutual TLS and access control with the certificates of `tankguard certs DIR`",
    )


def _add_robot(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robot",
        choices=[kind.value for kind in BackendKind],
        help="sim: the emulated robot (default); fci: a real one through pylibfranka",
    )
    parser.add_argument("--robot-ip", help="the real robot's FCI address (with --robot fci)")


def _transport(
    args: argparse.Namespace, role: Role, identity: ServiceRole, robot_name: object
) -> TransportConfig:
    """The service's zenoh options: flags over the [zenoh] table (and [zenoh.secure])."""
    from tankguard.protocol.transport import TransportConfig

    table = load_table(args.config, "zenoh")
    reject_unknown(table, _ZENOH_KEYS, "zenoh")
    config_file = args.zenoh_config
    if config_file is None and "config_file" in table:
        config_file = Path(string("zenoh.config_file", table["config_file"]))
    secure_table = dict(validated_table("zenoh.secure", table.get("secure", {})))
    return TransportConfig(
        role=role,
        connect=tuple(args.connect or _endpoints(table, "connect")),
        listen=tuple(args.listen or _endpoints(table, "listen")),
        config_file=config_file,
        secure=_secure(args.secure, secure_table, identity, robot_name),
    )


def _secure(
    flag: Path | None, table: Mapping[str, object], identity: ServiceRole, robot_name: object
) -> SecureConfig | None:
    """The secure profile from --secure DIR or [zenoh.secure] directory; None without."""
    from tankguard.protocol.transport import SecureConfig

    reject_unknown(table, _SECURE_KEYS, "zenoh.secure")
    if flag is None and "directory" not in table:
        return None
    directory = flag or Path(string("zenoh.secure.directory", table["directory"]))
    name = string("robot_name", robot_name) if robot_name is not None else DEFAULT_ROBOT_NAME
    replay = table.get("replay_robot", DEFAULT_REPLAY_ROBOT)
    return SecureConfig(
        directory,
        identity,
        robot_name=name,
        replay_robot=string("zenoh.secure.replay_robot", replay),
    )


def _endpoints(table: Mapping[str, object], key: str) -> tuple[str, ...]:
    """[zenoh] connect or listen: a list of endpoints."""
    value = table.get(key, [])
    if not isinstance(value, list):
        raise ValidationError(f"zenoh.{key}", "a list of endpoints", value, "be a list")
    return tuple(string(f"zenoh.{key}[{i}]", e) for i, e in enumerate(value))


def _settings(
    cls: type,
    args: argparse.Namespace,
    table_name: str,
    flags: Mapping[str, object],
    nested: set[str],
) -> dict[str, object]:
    """Defaults < the TOML table < the flags that were given; nested tables are left out."""
    table = load_table(args.config, table_name)
    fields = {f.name for f in dataclasses.fields(cls)} - {"transport"}
    reject_unknown(table, fields, table_name)
    values = {k: v for k, v in table.items() if k not in nested}
    values.update({k: v for k, v in flags.items() if v is not None})
    return values


def _robot_server(args: argparse.Namespace) -> int:
    from tankguard.backends.fci.config import FciConfig
    from tankguard.protocol.transport import Role
    from tankguard.services import robot_server
    from tankguard.sim_robot.config import SimConfig

    table = load_table(args.config, "robot_server")
    sim_table = dict(validated_table("robot_server.sim", table.get("sim", {})))
    if args.seed is not None:
        sim_table["seed"] = args.seed
    fci_table = dict(validated_table("robot_server.fci", table.get("fci", {})))
    if args.robot_ip:  # compose passes an empty value when none is set
        fci_table["robot_ip"] = args.robot_ip
    values = _settings(
        robot_server.RobotServerConfig,
        args,
        "robot_server",
        {
            "robot": args.robot,
            "robot_name": args.robot_name,
            "mode": args.mode,
            "ticks": args.ticks,
            "stats_file": args.stats,
            "await_services": tuple(args.await_.split(",")) if args.await_ is not None else None,
        },
        nested={"sim", "fci"},
    )
    config = construct(
        robot_server.RobotServerConfig,
        values
        | {
            "sim": SimConfig.from_mapping(sim_table),
            "fci": FciConfig.from_mapping(fci_table),
            "transport": _transport(
                args, Role.HUB, ServiceRole.ROBOT_SERVER, values.get("robot_name")
            ),
        },
    )
    return robot_server.main(config)


def _controller(args: argparse.Namespace) -> int:
    from tankguard.protocol.transport import Role
    from tankguard.services import controller

    values = _settings(
        controller.ControllerConfig,
        args,
        "controller",
        {
            "robot_name": args.robot_name,
            "law": args.law,
            "plan": args.plan,
            "budget": args.budget,
            "poll_us": args.poll_us,
        },
        nested=set(),
    )
    config = construct(
        controller.ControllerConfig,
        values | {"transport": _transport(args, Role.CLIENT, ServiceRole.CONTROLLER, None)},
    )
    return controller.main(config)


def _recorder(args: argparse.Namespace) -> int:
    from tankguard.protocol.transport import Role
    from tankguard.services import recorder

    values = _settings(
        recorder.RecorderConfig,
        args,
        "recorder",
        {"robot_name": args.robot_name, "output": args.output, "overwrite": args.overwrite or None},
        nested=set(),
    )
    config = construct(
        recorder.RecorderConfig,
        values | {"transport": _transport(args, Role.CLIENT, ServiceRole.RECORDER, None)},
    )
    return recorder.main(config)


def _alive(args: argparse.Namespace) -> int:
    """0 when every named service's liveliness token is there (a container's healthcheck)."""
    import time

    from tankguard.protocol.keys import RobotKeys
    from tankguard.protocol.transport import Role, open_session
    from tankguard.services.runtime import await_tokens

    transport = _transport(args, Role.CLIENT, ServiceRole.MONITOR, None)
    keys = RobotKeys(args.robot_name or DEFAULT_ROBOT_NAME)
    deadline = time.monotonic() + args.timeout
    with open_session(transport) as session:
        missing = await_tokens(
            session, keys.alive_prefix, set(args.services), lambda: time.monotonic() < deadline
        )
    if missing:
        print(f"alive: not alive within {args.timeout:g} s: {', '.join(sorted(missing))}")
        return 1
    return 0


def _overlay_settings(args: argparse.Namespace, view: Mapping[str, object]) -> dict[str, object]:
    """The plan overlay: on with --plan-overlay, --plan or --task; unless [view] says, the
    plan the [controller] table of the same file plays (as `tankguard up --view` runs it)."""
    if args.plan_overlay or args.plan is not None or args.task is not None:
        return {"plan_overlay": True}
    if "plan_overlay" in view:
        return {}
    controller = load_table(args.config, "controller")
    plan_laws = {LawName.PLAN.value, LawName.GUARDED.value, LawName.MONITOR.value}
    if controller.get("law") not in plan_laws:
        return {}
    files = {name: controller[name] for name in ("task", "plan") if name in controller}
    return {"plan_overlay": True} | files


def _view(args: argparse.Namespace) -> int:
    from tankguard.protocol.transport import Role
    from tankguard.services import live_view

    if args.write_layout is not None:
        from tankguard.services.foxglove_layout import layout_json

        args.write_layout.parent.mkdir(parents=True, exist_ok=True)
        args.write_layout.write_text(layout_json(args.robot_name or DEFAULT_ROBOT_NAME))
        print(f"view: wrote the Foxglove layout {args.write_layout}")
        return 0

    flags = {"robot_name": args.robot_name, "port": args.port, "rate_hz": args.rate}
    flags |= {"host": args.host, "task": args.task, "plan": args.plan}
    values = _settings(live_view.ViewConfig, args, "view", flags, nested=set())
    values |= _overlay_settings(args, values)
    config = construct(
        live_view.ViewConfig,
        values | {"transport": _transport(args, Role.CLIENT, ServiceRole.MONITOR, None)},
    )
    return live_view.main(config)


def _fci_server(args: argparse.Namespace) -> int:
    from tankguard.services.fci_wire import server
    from tankguard.sim_robot.config import SimConfig

    table = load_table(args.config, "fci_server")
    sim_table = dict(validated_table("fci_server.sim", table.get("sim", {})))
    if args.seed is not None:
        sim_table["seed"] = args.seed
    values = _settings(
        server.FciWireConfig,
        args,
        "fci_server",
        {
            "address": args.address,
            "seconds": args.seconds,
            "mode": args.mode,
            "connect": args.connect,
            "listen": args.listen,
            "robot_name": args.robot_name,
        },
        nested={"sim"},
    )
    sim = SimConfig.from_mapping(sim_table)
    return server.main(construct(server.FciWireConfig, values | {"sim": sim}))


def _replay(args: argparse.Namespace) -> int:
    from tankguard.protocol.transport import Role
    from tankguard.services import replay
    from tankguard.services.errors import ServiceConfigError

    rate = 0.0 if args.as_fast_as_possible else args.rate
    if args.view is not None:
        return _replay_in_view(args, rate)
    if args.plan is not None or args.task is not None:
        raise ServiceConfigError("replay: --plan and --task overlay a plan in the view: add --view")
    config = replay.ReplayConfig(
        recording=args.file,
        robot_name=args.robot_name or DEFAULT_ROBOT_NAME,
        rate=rate,
        await_services=tuple(args.await_.split(",")) if args.await_ else (),
        # Alone it is the hub the services connect to; told where a hub is, it joins it.
        transport=_transport(
            args, Role.CLIENT if args.connect else Role.HUB, ServiceRole.REPLAY, None
        ),
    )
    return replay.main(config)


def _replay_in_view(args: argparse.Namespace, rate: float) -> int:
    """The recording in the live view, scrubbed from Foxglove (services.view_playback)."""
    from tankguard.services import live_view, view_playback

    flags = {"robot_name": args.robot_name, "port": args.view, "task": args.task}
    flags |= {"plan": args.plan, "plan_overlay": args.plan is not None or args.task is not None}
    values = _settings(live_view.ViewConfig, args, "view", flags, nested=set())
    view = construct(live_view.ViewConfig, values)
    config = view_playback.PlaybackConfig(recording=args.file, speed=rate, view=view)
    return view_playback.main(config)


def _up_endpoint(args: argparse.Namespace) -> str:
    """The hub's endpoint: as given, else loopback (over TLS under the secure profile)."""
    from tankguard.protocol.transport import default_endpoint

    if args.endpoint is not None:
        return str(args.endpoint)
    return default_endpoint(secure=args.secure is not None)


def _up(args: argparse.Namespace) -> int:
    from tankguard.services import launcher

    config = launcher.StackConfig(
        robot=args.robot,
        robot_ip=args.robot_ip or None,
        robot_name=args.robot_name or DEFAULT_ROBOT_NAME,
        mode=args.mode,
        ticks=args.ticks,
        output=args.output,
        endpoint=_up_endpoint(args),
        config_file=args.config,
        overwrite=args.overwrite,
        pin=not args.no_pin,
        stats_file=args.stats,
        secure=args.secure,
        serve_fci=args.serve_fci,
        view_port=args.view,
    )
    return launcher.main(config)


def _add_view_port(p: argparse.ArgumentParser, help_text: str) -> None:
    """--view [PORT]: Foxglove's view, on 8765 when no port is given."""
    p.add_argument("--view", type=int, nargs="?", const=8765, metavar="PORT", help=help_text)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _ExactParser(prog="tankguard", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_ExactParser
    )

    p = sub.add_parser("robot-server", help="the Franka robot, emulated or real (the zenoh hub)")
    _add_common(p)
    _add_robot(p)
    p.add_argument("--mode", choices=[mode.value for mode in TimingMode])
    p.add_argument("--ticks", type=int, help="end after this many commands")
    p.add_argument("--seed", type=int, help="the sim's noise seed")
    p.add_argument("--await", dest="await_", help="services to wait for, comma-separated")
    p.add_argument("--stats", type=Path, help="write timing figures (JSON) here at the end")
    p.set_defaults(run=_robot_server)

    p = sub.add_parser("controller", help="the 1 kHz controller")
    _add_common(p)
    p.add_argument("--law", choices=[name.value for name in LawName])
    p.add_argument("--plan", type=Path, help="the plan law's plan file (default: the cached one)")
    p.add_argument(
        "--budget", type=Path, help="the guarded law's energy budget (tankguard plan --budget)"
    )
    p.add_argument(
        "--poll-us",
        type=int,
        help="poll this long for each state before blocking (real time on a CPU of its own)",
    )
    p.set_defaults(run=_controller)

    p = sub.add_parser("recorder", help="record tankguard/** to MCAP")
    _add_common(p)
    p.add_argument("--output", "-o", type=Path)
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    p.set_defaults(run=_recorder)

    p = sub.add_parser("alive", help="exit 0 when the named services are alive (a healthcheck)")
    _add_common(p)
    p.add_argument("services", nargs="+", help="service names: robot-server, controller, ...")
    p.add_argument("--timeout", type=float, default=5.0, help="how long to wait [s]")
    p.set_defaults(run=_alive)

    p = sub.add_parser("view", help="Foxglove's live view of tankguard/** (WebSocket, loopback)")
    _add_common(p)
    p.add_argument("--port", type=int, help="the WebSocket's port (default 8765; 0: a free one)")
    p.add_argument("--rate", type=float, help="the most messages a second a topic is shown at")
    p.add_argument("--host", help="the address the WebSocket binds (default 127.0.0.1)")
    p.add_argument(
        "--plan-overlay",
        action="store_true",
        help="overlay the plan the controller plays (q*, the command's parts): the task's "
        "cached plan unless --plan",
    )
    p.add_argument("--plan", type=Path, help="overlay this plan (q*, the command's parts)")
    p.add_argument("--task", type=Path, help="the plan's task file (default: the shipped task)")
    p.add_argument(
        "--write-layout", type=Path, metavar="FILE", help="write the Foxglove layout and exit"
    )
    p.set_defaults(run=_view)

    p = sub.add_parser("replay", help="publish a recording back onto zenoh with its timing")
    p.add_argument("file", type=Path, help="a recording (MCAP)")
    _add_common(p)
    p.add_argument("--rate", type=float, default=1.0, help="speed-up (1: real time, 0: no wait)")
    p.add_argument("--as-fast-as-possible", action="store_true", help="no waiting (as --rate 0)")
    p.add_argument("--await", dest="await_", help="services to wait for, comma-separated")
    _add_view_port(
        p, "into Foxglove's view on this port (default 8765) instead, scrubbed from its bar"
    )
    p.add_argument("--plan", type=Path, help="with --view: overlay this plan")
    p.add_argument("--task", type=Path, help="with --view: the plan's task file")
    p.set_defaults(run=_replay)

    p = sub.add_parser(
        "fci-server", help="the emulated robot on libfranka's own wire (a robot's address)"
    )
    p.add_argument("--address", help="the robot's address (port 1337; default: 127.0.0.1)")
    p.add_argument("--seconds", type=float, help="end after this long (default: until Ctrl-C)")
    p.add_argument(
        "--mode",
        choices=[mode.value for mode in TimingMode],
        help="the robot's clock in a motion (default: realtime; lockstep waits for each command)",
    )
    p.add_argument("--seed", type=int, help="the sim's noise seed")
    p.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="a stack's zenoh hub: publish the sim's truth there (a robot-server bridges it)",
    )
    p.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help="be the zenoh hub: publish the whole record (states, commands, truth) for a recorder",
    )
    p.add_argument("--robot-name", help="the robot's name in the key space (default: panda)")
    p.add_argument(
        "--config",
        type=Path,
        help="TOML file: [fci_server] (address, seconds, mode, connect, listen, robot_name, sim)",
    )
    p.set_defaults(run=_fci_server)

    p = sub.add_parser("up", help="robot-server, controller and recorder as processes")
    p.add_argument("--config", type=Path, help="tankguard TOML file handed to every service")
    p.add_argument("--robot-name", help="the robot's name in the key space (default: panda)")
    _add_robot(p)
    p.add_argument("--mode", choices=[mode.value for mode in TimingMode])
    p.add_argument("--ticks", type=int, help="end the run after this many ticks")
    p.add_argument("--output", "-o", type=Path, default=Path("recordings/run.mcap"))
    p.add_argument("--overwrite", action="store_true", help="replace an existing recording")
    p.add_argument("--stats", type=Path, help="the robot-server's timing figures (JSON) here")
    p.add_argument(
        "--no-pin", action="store_true", help="do not share one CPU between server and controller"
    )
    # default: resolved in _up_endpoint (the transport module is not light)
    p.add_argument("--endpoint", help="the hub's endpoint")
    p.add_argument(
        "--secure", type=Path, metavar="DIR", help="every service in the secure profile (mTLS)"
    )
    _add_view_port(p, "also Foxglove's live view (tankguard view) on this port (default 8765)")
    p.add_argument(
        "--serve-fci",
        action="store_true",
        help="the emulated robot on libfranka's wire at --robot-ip (default 127.0.0.1), recorded",
    )
    p.set_defaults(run=_up)

    tools.add_parsers(sub)
    _add_experiment_parsers(sub)
    _add_profile_parser(sub)
    return parser


def _add_profile_parser(sub: argparse._SubParsersAction[_ExactParser]) -> None:
    """profile: cli.profile's command."""
    p = sub.add_parser(
        "profile", help="the robot's estimate at rest and along the task, per mismatch profile"
    )
    p.add_argument(
        "profiles", nargs="*", default=["panda", "default"], help="profile names (panda default)"
    )
    p.add_argument("--robot-seed", type=int, default=0, help="which arm (its links' errors)")
    p.add_argument("--seed", type=int, default=0, help="the runs' noise seed")
    p.add_argument("--rest-only", action="store_true", help="no task run")
    p.add_argument("--output", "-o", type=Path, default=Path("recordings/profile"))
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_LazyCommand("tankguard.cli.profile:profile"))


def _add_experiment_parsers(sub: argparse._SubParsersAction[_ExactParser]) -> None:
    """experiment, compare, sweep and misses: cli.battery's commands."""
    p = sub.add_parser("experiment", help="run a battery of nominal and collision scenarios")
    p.add_argument("battery", type=Path)
    p.add_argument("--output", "-o", type=Path, default=Path("recordings/battery"))
    p.add_argument(
        "--services",
        action="store_true",
        help="each run over the services on zenoh, not in one process (slower; no probe)",
    )
    p.add_argument(
        "--generate",
        type=int,
        metavar="N",
        help="also N collision scenarios drawn from a seed (a [[generate]] table's defaults)",
    )
    p.add_argument("--generate-seed", type=int, default=0, help="the draw's seed (default 0)")
    p.add_argument(
        "--adapted-budget",
        action="store_true",
        help="the tanks' budget adapted run by run over the training runs, not calibrated at once",
    )
    p.add_argument(
        "--keep-recordings",
        choices=["notable", "all"],
        default="notable",
        help="whose MCAPs stay beside every run's signals: the training runs' and those that "
        "tell something (a miss, an alarm; default), or all",
    )
    p.add_argument(
        "--profile",
        help="the runs' mismatch profile where they name none, a table's base: panda, default "
        "or ideal (default: the file's profile, else panda)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="run on a local Dask cluster of N worker processes (loopback only)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster at ADDRESS (tcp://HOST:8786); DIR must be shared",
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_LazyCommand("tankguard.cli.battery:experiment"))
    p = sub.add_parser(
        "compare", help="the detector table of a battery directory, its figures and page"
    )
    p.add_argument("dir", type=Path)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_LazyCommand("tankguard.cli.battery:compare_dir"))
    p = sub.add_parser("sweep", help="each detector's ROC over a battery directory (JSON)")
    p.add_argument("dir", type=Path)
    p.set_defaults(run=_LazyCommand("tankguard.cli.battery:sweep"))
    p = sub.add_parser(
        "misses",
        help="the tanks' misses and late detections on a battery directory, and why; the "
        "guarded runs that pressed harder than blind, and when",
    )
    p.add_argument("dir", type=Path)
    p.add_argument(
        "--detector",
        default="tank",
        help="the comparison's detector row to explain (default: tank; e.g. tank_or_still_force)",
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_LazyCommand("tankguard.cli.battery:misses"))


def main(argv: Sequence[str] | None = None) -> int:
    """The console script: parse, run, and turn our errors into one line and exit code 1."""
    args = build_parser().parse_args(argv)
    run: _Run = args.run
    try:
        return run(args)
    except KeyboardInterrupt:
        return 130
    except Exception as exc:
        if not isinstance(exc, EXPECTED_ERRORS):
            raise
        report_error(f"tankguard {args.command}", exc)
        return 1

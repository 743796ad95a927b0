"""What a battery directory holds, by name: its index, its budget, its figures; the index's
records (written by workflows.battery, read back by the comparison) and the body part of a
collision run as the comparison reads it from the index.

An index is read back as the records it was written from; one that another or an older tool
wrote and that lacks what they need raises BatteryIndexError naming the key, never a KeyError
from inside the comparison.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final, Literal, TypeAlias, TypeVar

from tankguard.analysis.battery.probe import ProbeRamp
from tankguard.analysis.errors import AnalysisError
from tankguard.protocol.body_regions import region_model
from tankguard.protocol.json_record import JsonObject, JsonRecord, json_object
from tankguard.protocol.validation import ValidationError, integer, number, string

__all__ = [
    "BUDGET_FILE",
    "FIGURES_DIR",
    "INDEX_FILE",
    "BatteryDirError",
    "BatteryIndex",
    "BatteryIndexError",
    "BodyPart",
    "FailedRun",
    "IndexEntry",
    "RefusedScenario",
    "RunKind",
    "read_index",
]

INDEX_FILE: Final = "index.json"
BUDGET_FILE: Final = "budget.npz"
FIGURES_DIR: Final = "figures"


RunKind: TypeAlias = Literal["training", "nominal", "blind", "guarded"]
"""training: monitor-only, tunes the detectors; nominal: judged; blind: a collision that nothing
answers but the robot's reflex; guarded: the same collision, the tanks react."""
_RUN_KINDS: Final[tuple[RunKind, ...]] = ("training", "nominal", "blind", "guarded")
_T = TypeVar("_T")
_N = TypeVar("_N", "RefusedScenario", "FailedRun")


class BatteryDirError(AnalysisError, ValueError):
    """A battery directory lacks what the comparison reads; the message says how to make it."""


class BatteryIndexError(BatteryDirError):
    """A battery's index.json is not of the shape this tankguard writes; the message names where."""


@dataclass(frozen=True)
class BodyPart:
    """A collision run's body part: its scenario's name, region, whether it is clamped, and the
    task phase it stands in (None: an explicit place)."""

    name: str
    region: str
    constrained: bool
    phase: str | None

    @classmethod
    def of(cls, name: str, human: Mapping[str, object]) -> BodyPart:
        """From a scenario's [human] table (as a battery's index keeps it)."""
        phase = human.get("phase")
        return cls(
            name=name,
            region=str(human["region"]),
            constrained=bool(human["constrained"]),
            phase=None if phase is None else str(phase),
        )

    @property
    def stiffness(self) -> float:
        """[N/m] ISO/TS 15066's contact stiffness of the region: the body's spring."""
        return region_model(self.region).stiffness

    @property
    def force_limit_n(self) -> float:
        """[N] ISO/TS 15066's transient force limit of the region (quasi-static if clamped)."""
        return region_model(self.region).force_limit(constrained=self.constrained)


@dataclass(frozen=True)
class RefusedScenario(JsonRecord):
    """A collision scenario of the battery file that could not be placed, and why."""

    name: str
    reason: str


@dataclass(frozen=True)
class FailedRun(JsonRecord):
    """A run of the battery that did not come back (its worker died twice, or it raised): its
    name (scenario.kind) and why."""

    name: str
    reason: str


@dataclass(frozen=True)
class IndexEntry(JsonRecord):
    """One recorded run of a battery: its scenario, kind, MCAP (beside the index; None: not
    kept, the run told nothing its signals do not), its detector signals' file (None: an older
    battery's, read from the MCAP), the sim's mismatch and body part as set, the probe after a
    guarded collision (in-process only), and the live alarms [s] as recorded (None: not
    raised)."""

    name: str
    kind: RunKind
    mcap: str | None
    seed: int
    mismatch: JsonObject = field(default_factory=dict)
    human: JsonObject | None = None
    probe: ProbeRamp | None = None
    live_alarm_s: Mapping[str, float | None] = field(default_factory=dict)
    signals: str | None = None

    def mcap_in(self, out: Path) -> Path:
        """The run's MCAP in the battery directory out; BatteryDirError if it was not kept."""
        if self.mcap is None:
            raise BatteryDirError(
                f"{out}: {self.name}.{self.kind} kept no MCAP (its signals only): run the "
                "battery again with --keep-recordings all for every run's"
            )
        return out / self.mcap

    @property
    def part(self) -> BodyPart:
        """The collision run's body part (from_json made sure a collision run has one)."""
        if self.human is None:
            raise BatteryIndexError(f"{self.name}.{self.kind}: a collision run without a human")
        return BodyPart.of(self.name, self.human)


@dataclass(frozen=True)
class BatteryIndex(JsonRecord):
    """A battery directory's index.json: the battery, how many nominal runs tuned, every run in
    order, the scenarios refused, and the runs that failed (a worker that died twice, an
    error) by name and reason."""

    battery: str
    training: int
    runs: tuple[IndexEntry, ...]
    refused: tuple[RefusedScenario, ...] = ()
    failed: tuple[FailedRun, ...] = ()

    @classmethod
    def from_json(cls, data: object, where: str = INDEX_FILE) -> BatteryIndex:
        """The index of data as json.load reads it; BatteryIndexError naming the first key that
        is missing or not of its type."""
        index = _object(data, where)
        runs = _list(index, "runs", where)
        refused = _list(index, "refused", where, optional=True)
        failed = _list(index, "failed", where, optional=True)
        return cls(
            battery=_str(index, "battery", where),
            training=_int(index, "training", where),
            runs=tuple(_entry(item, f"{where}: runs[{i}]") for i, item in enumerate(runs)),
            refused=tuple(
                _named_reason(item, f"{where}: refused[{i}]", RefusedScenario)
                for i, item in enumerate(refused)
            ),
            failed=tuple(
                _named_reason(item, f"{where}: failed[{i}]", FailedRun)
                for i, item in enumerate(failed)
            ),
        )


def read_index(out: Path) -> BatteryIndex:
    """The index of the battery directory out; BatteryDirError if there is none, and
    BatteryIndexError if it is not one."""
    path = out / INDEX_FILE
    if not path.exists():
        raise BatteryDirError(f"{out}: no {INDEX_FILE}: run `tankguard experiment` into it first")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise BatteryIndexError(f"{path}: not JSON: {exc}") from None
    return BatteryIndex.from_json(data, str(path))


def _object(value: object, where: str) -> JsonObject:
    if not isinstance(value, dict):
        raise BatteryIndexError(f"{where}: expected an object, got {value!r}")
    return json_object(value)


def _present(data: JsonObject, key: str, where: str) -> object:
    if key not in data:
        raise BatteryIndexError(f"{where}: no {key!r}")
    return data[key]


def _checked(value: object, where: str, check: Callable[[str, object], _T]) -> _T:
    """value through one of validation's checks, its complaint as a BatteryIndexError."""
    try:
        return check(where, value)
    except ValidationError as exc:
        raise BatteryIndexError(f"{where}: {exc.reason}") from None


def _str(data: JsonObject, key: str, where: str) -> str:
    return _checked(_present(data, key, where), f"{where}: {key!r}", string)


def _optional_str(data: JsonObject, key: str, where: str) -> str | None:
    value = data.get(key)
    return None if value is None else _checked(value, f"{where}: {key!r}", string)


def _int(data: JsonObject, key: str, where: str) -> int:
    return _checked(_present(data, key, where), f"{where}: {key!r}", integer)


def _number(value: object, where: str) -> float:
    return _checked(value, where, number)


def _list(data: JsonObject, key: str, where: str, *, optional: bool = False) -> list[object]:
    value = data.get(key, []) if optional else _present(data, key, where)
    if not isinstance(value, list):
        raise BatteryIndexError(f"{where}: {key!r}: expected a list, got {value!r}")
    return list(value)


def _kind(data: JsonObject, where: str) -> RunKind:
    kind = _str(data, "kind", where)
    for valid in _RUN_KINDS:
        if kind == valid:
            return valid
    raise BatteryIndexError(f"{where}: 'kind': expected one of {_RUN_KINDS}, got {kind!r}")


def _human(data: JsonObject, kind: RunKind, where: str) -> JsonObject | None:
    value = data.get("human")
    if value is None:
        if kind in ("blind", "guarded"):
            raise BatteryIndexError(f"{where}: a {kind} run needs its 'human'")
        return None
    human = _object(value, f"{where}: 'human'")
    _str(human, "region", f"{where}: 'human'")
    if not isinstance(_present(human, "constrained", f"{where}: 'human'"), bool):
        raise BatteryIndexError(f"{where}: 'human': 'constrained': expected true or false")
    return human


def _probe(value: object, where: str) -> ProbeRamp | None:
    if value is None:
        return None
    probe = _object(value, where)
    direction = _list(probe, "direction", where)
    if len(direction) != 3:
        raise BatteryIndexError(f"{where}: 'direction': expected 3 numbers, got {direction!r}")
    x, y, z = (_number(d, f"{where}: 'direction'") for d in direction)
    try:
        return ProbeRamp(
            start_s=_number(_present(probe, "start_s", where), f"{where}: 'start_s'"),
            direction=(x, y, z),
            step_n=_number(_present(probe, "step_n", where), f"{where}: 'step_n'"),
            step_s=_number(_present(probe, "step_s", where), f"{where}: 'step_s'"),
            steps=_int(probe, "steps", where),
            body=_str(probe, "body", where),
        )
    except ValueError as exc:
        raise BatteryIndexError(f"{where}: {exc}") from None


def _named_reason(item: object, where: str, record: type[_N]) -> _N:
    named = _object(item, where)
    return record(_str(named, "name", where), _str(named, "reason", where))


def _entry(item: object, where: str) -> IndexEntry:
    entry = _object(item, where)
    kind = _kind(entry, where)
    alarms = _object(entry.get("live_alarm_s", {}), f"{where}: 'live_alarm_s'")
    mcap = _optional_str(entry, "mcap", where)
    signals = _optional_str(entry, "signals", where)
    if mcap is None and signals is None:
        raise BatteryIndexError(f"{where}: neither an 'mcap' nor a 'signals' file")
    return IndexEntry(
        name=_str(entry, "name", where),
        kind=kind,
        mcap=mcap,
        signals=signals,
        seed=_int(entry, "seed", where),
        mismatch=_object(entry.get("mismatch", {}), f"{where}: 'mismatch'"),
        human=_human(entry, kind, where),
        probe=_probe(entry.get("probe"), f"{where}: 'probe'"),
        live_alarm_s={
            name: None if at is None else _number(at, f"{where}: 'live_alarm_s': {name!r}")
            for name, at in alarms.items()
        },
    )

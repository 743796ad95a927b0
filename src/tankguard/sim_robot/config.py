"""The emulated robot's configuration: one frozen, validated dataclass, loadable from TOML.

Defaults live here and only here. ``SimConfig.from_mapping`` takes the plain dict a TOML file
gives (lists for vectors, a profile name or a table of values for the mismatch, a bool or a
table for the table and for the world, a table for the human) and rejects unknown keys with the
list of valid ones; ``SimConfig.to_mapping`` is its inverse, e.g. a scenario's sim written into
a robot-server's TOML.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Final

from tankguard.protocol.environment import PegInHole
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.robot import (
    DEFAULT_LOWER_FORCE_THRESHOLDS,
    DEFAULT_LOWER_TORQUE_THRESHOLDS,
    DEFAULT_UPPER_FORCE_THRESHOLDS,
    DEFAULT_UPPER_TORQUE_THRESHOLDS,
    HAND_MAX_WIDTH,
    NUM_JOINTS,
    Q_MAX,
    Q_MIN,
    Q_START,
)
from tankguard.protocol.validation import (
    boolean,
    construct,
    floats,
    integer,
    number,
    reject_unknown,
    reraised,
)
from tankguard.sim_robot.collision import CollisionThresholds
from tankguard.sim_robot.errors import CollisionBehaviorError, SimConfigError
from tankguard.sim_robot.human import HumanContact
from tankguard.sim_robot.mujoco_panda import Table

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

__all__ = [
    "DEFAULT_PROFILE",
    "IDEAL_PROFILE",
    "MISMATCH_PROFILES",
    "PANDA_PROFILE",
    "MismatchProfile",
    "SimConfig",
    "profile_named",
]

# libfranka treats a cutoff at or above 1 kHz as "no filter" (kMaxCutoffFrequency).
_MAX_CUTOFF_HZ: Final = 1000.0


# Decorates what validates: its ValidationErrors become SimConfigErrors.
_checked = reraised(SimConfigError.from_validation)


@dataclass(frozen=True, slots=True)
class MismatchProfile:
    """How the true robot differs from perfect sensors and from the robot's model of itself.

    The defaults resemble a real Panda. All noise is white, Gaussian, drawn once per tick from
    the robot's one seeded Generator.

    Attributes:
        q_noise: noise on q, standard deviation [rad]; 2e-5 is the order of the Panda's encoder
            resolution.
        dq_noise: noise on dq [rad/s]; 1e-3, as the robot's filtered velocity estimate.
        tau_j_noise: noise on tau_J [N m]; 0.05, as the link-side torque sensors.
        friction_scale: physical friction = friction_scale x the Gaz et al. model [-].
        friction_compensation: the robot adds friction_compensation x the Gaz model at the
            measured velocity; 0.8 leaves 20 % of the friction as residual [-]. The residual
            never reaches the estimate (tau_J is measured after the friction, link side), only
            the motion.
        hand_mass_error: true minus believed mass of the hand body [kg]; the believed one is
            franka_description's 0.73 kg. Default 0: the Gaz model has no stiction, so any
            gravity-model error makes an arm under a zero torque command drift (5 g at the
            hand: ~2 cm in 2 s). Set it (or the payload masses) to study model error.
        payload_mass: true mass of a payload at the flange [kg].
        believed_payload_mass: the payload mass the robot's model assumes, m_load [kg].
        payload_com: centre of mass of both payloads in the flange frame, F_x_Cload [m].
        link_mass_error: relative standard deviation of each link's (and the hand's) true
            mass against the URDF's, which the robot's and the controller's models keep [-].
        link_com_error: standard deviation of each true centre of mass's shift, per axis [m].
        link_inertia_error: relative standard deviation of each true inertia tensor's scale.
        robot_seed: which arm: seeds its links' errors, drawn once per robot
            (sim_robot.inertial_errors), apart from the per-run noise.
        tau_j_offset: the torque sensors' offsets, a standard deviation per joint [N m]; they
            drift as an Ornstein-Uhlenbeck process of this stationary spread, from a draw of it
            at the start of a run (sim_robot.sensor_offsets; robot and run seed).
        tau_j_offset_time: the drift's time constant [s].
    """

    q_noise: float = 2e-5
    dq_noise: float = 1e-3
    tau_j_noise: float = 0.05
    friction_scale: float = 1.0
    friction_compensation: float = 0.8
    hand_mass_error: float = 0.0
    payload_mass: float = 0.0
    believed_payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.05)
    link_mass_error: float = 0.0
    link_com_error: float = 0.0
    link_inertia_error: float = 0.0
    robot_seed: int = 0
    tau_j_offset: float = 0.0
    tau_j_offset_time: float = 600.0

    @_checked
    def __post_init__(self) -> None:
        owner = "MismatchProfile"
        for name in (
            "q_noise",
            "dq_noise",
            "tau_j_noise",
            "friction_scale",
            "friction_compensation",
            "payload_mass",
            "believed_payload_mass",
            "tau_j_offset",
        ):
            object.__setattr__(
                self, name, number(f"{owner}.{name}", getattr(self, name), minimum=0.0)
            )
        object.__setattr__(
            self,
            "hand_mass_error",
            number(f"{owner}.hand_mass_error", self.hand_mass_error, minimum=-0.5),
        )
        object.__setattr__(self, "payload_com", floats(f"{owner}.payload_com", self.payload_com, 3))
        # Beyond these a draw is no longer an identified arm but another robot.
        for name, most in (
            ("link_mass_error", 0.5),
            ("link_com_error", 0.05),
            ("link_inertia_error", 0.5),
        ):
            value = number(f"{owner}.{name}", getattr(self, name), minimum=0.0, maximum=most)
            object.__setattr__(self, name, value)
        object.__setattr__(
            self, "robot_seed", integer(f"{owner}.robot_seed", self.robot_seed, minimum=0)
        )
        time = number(
            f"{owner}.tau_j_offset_time", self.tau_j_offset_time, minimum=0.0, strict_minimum=True
        )
        object.__setattr__(self, "tau_j_offset_time", time)

    @property
    def perturbs_links(self) -> bool:
        """Whether the plant's links differ from the URDF."""
        return bool(self.link_mass_error or self.link_com_error or self.link_inertia_error)

    @classmethod
    @_checked
    def from_mapping(cls, mapping: Mapping[str, object], base: str = "panda") -> MismatchProfile:
        """From a TOML table; an optional key "profile" names the base (default: base)."""
        valid = ("profile", *(f.name for f in dataclasses.fields(cls)))
        reject_unknown(mapping, valid, "MismatchProfile")
        values = dict(mapping)
        base_profile = profile_named(values.pop("profile", base))
        fields = {f.name: getattr(base_profile, f.name) for f in dataclasses.fields(base_profile)}
        return construct(cls, {**fields, **values})


DEFAULT_PROFILE: Final = MismatchProfile()
"""The sensors' noise and the joints' residual friction; the robot's model of its links exact
(the default before PANDA_PROFILE, kept under its name "default")."""
IDEAL_PROFILE: Final = MismatchProfile(
    q_noise=0.0,
    dq_noise=0.0,
    tau_j_noise=0.0,
    # No friction at all is the same plant as friction fully compensated, and cheaper.
    friction_scale=0.0,
    friction_compensation=0.0,
    hand_mass_error=0.0,
    payload_mass=0.0,
    believed_payload_mass=0.0,
)
PANDA_PROFILE: Final = dataclasses.replace(
    DEFAULT_PROFILE,
    link_mass_error=0.03,
    link_com_error=0.003,
    link_inertia_error=0.07,
    tau_j_offset=0.25,
    tau_j_offset_time=600.0,
)
"""DEFAULT_PROFILE and a real arm's model error: per-link errors in the middle of an identified
model's (mass 3 %, centre of mass 3 mm, inertia 7 %: 1-2 % of the gravity torques, as Gaz et
al.'s 1.4 % residual against measured torques), torque-sensor offsets of 0.25 N m drifting over
minutes. Calibrated so that the estimate's wrench at rest is of the order reported for real
arms, about 2 N and 0.5 N m, pose dependent (README; `tankguard profile`)."""
MISMATCH_PROFILES: Final[Mapping[str, MismatchProfile]] = {
    "panda": PANDA_PROFILE,
    "default": DEFAULT_PROFILE,
    "ideal": IDEAL_PROFILE,
}


def profile_named(name: object) -> MismatchProfile:
    """The mismatch profile of this name; SimConfigError naming the valid ones."""
    if not isinstance(name, str) or name not in MISMATCH_PROFILES:
        raise SimConfigError(
            f"unknown mismatch profile {name!r}; valid profiles: {', '.join(MISMATCH_PROFILES)}"
        )
    return MISMATCH_PROFILES[name]


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Configuration of the emulated robot.

    Attributes:
        seed: seeds the one numpy Generator of all noise; same seed, bit-identical runs.
        mismatch: plant vs sensors vs the robot's model (see MismatchProfile). The default,
            PANDA_PROFILE: noise q 2e-5 rad, dq 1e-3 rad/s, tau_J 0.05 N m per tick; physical
            friction the Gaz model, 80 % compensated; the links' inertials off the URDF as an
            identified model's are; drifting torque-sensor offsets. DEFAULT_PROFILE ("default"):
            the same without the links' errors and offsets. IDEAL_PROFILE: none of these.
        q_init: initial joint positions, inside [Q_MIN, Q_MAX] [rad].
        finger_width_init: initial finger width, in [0, 0.08] [m].
        rate_limit: libfranka's limitRate on the commanded torques (1000 N m/s).
        lowpass_cutoff_hz: libfranka's first-order filter on the commanded torques [Hz];
            None (or 1000, libfranka's maximum) for none. libfranka's default is 100.
        lower_torque_thresholds, upper_torque_thresholds: joint contact / collision [N m].
        lower_force_thresholds, upper_force_thresholds: Cartesian contact / collision
            [N] and [N m]. Defaults: franka_ros's.
        table: the table box of the scene, or None for no table. With a world, the world's
            table_height wins: the table is moved to it (centre, size and thickness kept), and
            it must carry the stand's and the block's footprints.
        floor: a floor plane at z = 0.
        observer_gain: K_O of the momentum observer, its bandwidth [1/s]; 100 gives a 10 ms
            time constant (a 37 N m step crosses an 18 N m threshold in ~10 ms).
        observer_cutoff_hz: the low-pass after the observer that makes tau_ext_hat_filtered
            [Hz]; None for none. With the defaults the estimate's noise at rest is ~0.05 N m
            (peaks ~0.2 N m), far below the franka_ros thresholds.
        wrench_damping: lambda of the damped least squares J^T F = tau_ext [m]; small against
            the Jacobian's singular values away from singularities.
        stop_stiffness: joint stiffness of the stop controller's hold [N m/rad].
        stop_damping: joint damping of the stop controller's brake and hold [N m s/rad];
            integrated implicitly by MuJoCo, so any value is stable.
        stop_hold_velocity: below this joint speed (all joints) braking ends and the pose is
            held where the robot stopped [rad/s].
        stop_brake_time: braking ends at the latest after this long, so that a persistent
            push is held against rather than damped through [s].
        world: the peg-in-hole world (stand, peg, block with the hole, spring plate), built from
            the protocol's PegInHole as the task file's [environment]; None for none.
        human: a human body part entering the scene (sim_robot.human); None for none. Placed
            by a scenario file (workflows.scenario); in the robot-server's TOML a table of
            HumanContact's fields.
    """

    seed: int = 0
    mismatch: MismatchProfile = PANDA_PROFILE
    q_init: tuple[float, ...] = tuple(float(x) for x in Q_START)
    finger_width_init: float = HAND_MAX_WIDTH
    rate_limit: bool = True
    lowpass_cutoff_hz: float | None = 100.0
    lower_torque_thresholds: tuple[float, ...] = tuple(DEFAULT_LOWER_TORQUE_THRESHOLDS.tolist())
    upper_torque_thresholds: tuple[float, ...] = tuple(DEFAULT_UPPER_TORQUE_THRESHOLDS.tolist())
    lower_force_thresholds: tuple[float, ...] = tuple(DEFAULT_LOWER_FORCE_THRESHOLDS.tolist())
    upper_force_thresholds: tuple[float, ...] = tuple(DEFAULT_UPPER_FORCE_THRESHOLDS.tolist())
    table: Table | None = field(default_factory=Table)
    floor: bool = True
    observer_gain: float = 100.0
    observer_cutoff_hz: float | None = 50.0
    wrench_damping: float = 0.01
    stop_stiffness: tuple[float, ...] = (2000.0, 2000.0, 2000.0, 2000.0, 1000.0, 1000.0, 500.0)
    stop_damping: tuple[float, ...] = (80.0, 80.0, 80.0, 80.0, 40.0, 30.0, 20.0)
    stop_hold_velocity: float = 0.02
    stop_brake_time: float = 0.05
    world: PegInHole | None = None
    human: HumanContact | None = None

    @_checked
    def __post_init__(self) -> None:
        owner = "SimConfig"
        object.__setattr__(self, "seed", integer(f"{owner}.seed", self.seed))
        if not isinstance(self.mismatch, MismatchProfile):
            raise SimConfigError(
                f"SimConfig.mismatch must be a MismatchProfile, got {self.mismatch!r}"
            )
        q_init = floats(f"{owner}.q_init", self.q_init, NUM_JOINTS)
        outside = [i for i, q in enumerate(q_init) if not float(Q_MIN[i]) <= q <= float(Q_MAX[i])]
        if outside:
            raise SimConfigError(
                f"SimConfig.q_init joints {outside} are outside the joint limits "
                f"Q_MIN {Q_MIN.tolist()} .. Q_MAX {Q_MAX.tolist()}: {list(q_init)}"
            )
        object.__setattr__(self, "q_init", q_init)
        width = number(f"{owner}.finger_width_init", self.finger_width_init, minimum=0.0)
        if width > HAND_MAX_WIDTH:
            raise SimConfigError(
                f"SimConfig.finger_width_init must be in [0, {HAND_MAX_WIDTH}], got {width}"
            )
        object.__setattr__(self, "finger_width_init", width)
        for name in ("rate_limit", "floor"):
            boolean(f"{owner}.{name}", getattr(self, name))
        for name in ("lowpass_cutoff_hz", "observer_cutoff_hz"):
            value = getattr(self, name)
            if value is not None:
                cutoff = number(f"{owner}.{name}", value, minimum=0.0)
                if not 0.0 < cutoff <= _MAX_CUTOFF_HZ:
                    raise SimConfigError(
                        f"SimConfig.{name} must be None or in (0, {_MAX_CUTOFF_HZ}], got {value}"
                    )
                object.__setattr__(self, name, cutoff)
        for name in ("lower_torque_thresholds", "upper_torque_thresholds"):
            object.__setattr__(
                self, name, floats(f"{owner}.{name}", getattr(self, name), NUM_JOINTS)
            )
        for name in ("lower_force_thresholds", "upper_force_thresholds"):
            object.__setattr__(self, name, floats(f"{owner}.{name}", getattr(self, name), 6))
        try:
            self.collision_thresholds()
        except CollisionBehaviorError as exc:
            raise SimConfigError(f"SimConfig thresholds: {exc}") from exc
        if self.table is not None and not isinstance(self.table, Table):
            raise SimConfigError(f"SimConfig.table must be a Table or None, got {self.table!r}")
        if self.world is not None:
            if not isinstance(self.world, PegInHole):
                raise SimConfigError(
                    f"SimConfig.world must be a PegInHole or None, got {self.world!r}"
                )
            if self.table is not None:
                table = dataclasses.replace(self.table, height=self.world.table_height)
                _check_footprints(table, self.world)
                object.__setattr__(self, "table", table)
        if self.human is not None and not isinstance(self.human, HumanContact):
            raise SimConfigError(
                f"SimConfig.human must be a HumanContact or None, got {self.human!r}"
            )
        gain = number(f"{owner}.observer_gain", self.observer_gain, minimum=0.0)
        if gain * 1e-3 >= 1.0 or gain == 0.0:
            raise SimConfigError(
                f"SimConfig.observer_gain must be in (0, 1000) 1/s at 1 kHz, got {gain}"
            )
        object.__setattr__(self, "observer_gain", gain)
        object.__setattr__(
            self,
            "wrench_damping",
            number(f"{owner}.wrench_damping", self.wrench_damping, minimum=0.0),
        )
        for name in ("stop_stiffness", "stop_damping"):
            values = floats(f"{owner}.{name}", getattr(self, name), NUM_JOINTS)
            if min(values) < 0.0:
                raise SimConfigError(f"SimConfig.{name} must be >= 0, got {list(values)}")
            object.__setattr__(self, name, values)
        for name in ("stop_hold_velocity", "stop_brake_time"):
            object.__setattr__(
                self, name, number(f"{owner}.{name}", getattr(self, name), minimum=0.0)
            )

    def collision_thresholds(self) -> CollisionThresholds:
        """The initial set_collision_behavior thresholds (raises CollisionBehaviorError)."""
        return CollisionThresholds.create(
            self.lower_torque_thresholds,
            self.upper_torque_thresholds,
            self.lower_force_thresholds,
            self.upper_force_thresholds,
        )

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The valid keys of from_mapping."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    @_checked
    def from_mapping(cls, mapping: Mapping[str, object]) -> SimConfig:
        """From a plain dict, e.g. a parsed TOML table; unknown keys raise SimConfigError.

        mismatch may be a profile name ("panda", "default", "ideal") or a table of MismatchProfile
        fields with an optional "profile" base; table may be a bool or a table of Table fields;
        world may be a bool (true: the default PegInHole) or a table of PegInHole fields, as
        the task file's [environment]; human a table of HumanContact fields (region by name).
        TOML has no None: false stands for it (table, world, human and the cutoffs).
        """
        if not isinstance(mapping, Mapping):
            raise SimConfigError(f"SimConfig needs a mapping, got {type(mapping).__name__}")
        reject_unknown(mapping, cls.field_names(), "SimConfig")
        values: dict[str, object] = dict(mapping)
        if "mismatch" in values:
            mismatch = values["mismatch"]
            if isinstance(mismatch, str):
                values["mismatch"] = profile_named(mismatch)
            elif isinstance(mismatch, Mapping):
                values["mismatch"] = MismatchProfile.from_mapping(mismatch)
        if "table" in values:
            values["table"] = _table_from(values["table"])
        if "world" in values:
            values["world"] = _world_from(values["world"])
        if "human" in values:
            values["human"] = _human_from(values["human"])
        for name in ("lowpass_cutoff_hz", "observer_cutoff_hz"):
            if values.get(name) is False:
                values[name] = None
        return construct(cls, values)

    def to_mapping(self) -> dict[str, object]:
        """The TOML-able table from_mapping reads back to an equal SimConfig: every field, the
        nested ones as tables, vectors as lists, None as false."""
        return {
            f.name: False if getattr(self, f.name) is None else _plain(getattr(self, f.name))
            for f in dataclasses.fields(self)
        }


def _plain(value: object) -> object:
    """value with dataclasses as dicts, tuples as lists and enums as their values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Enum):
        return value.value
    return value


@_checked
def _fields_from(cls: type[DataclassInstance], owner: str, mapping: Mapping[str, object]) -> object:
    """A dataclass from a TOML table: unknown and missing keys named."""
    fields = dataclasses.fields(cls)
    reject_unknown(mapping, tuple(f.name for f in fields), owner)
    missing = [
        f.name
        for f in fields
        if f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
        and f.name not in mapping
    ]
    if missing:
        raise SimConfigError(f"{owner} needs the keys {missing}")
    return construct(cls, mapping)


def _human_from(value: object) -> object:
    if value is False or value is None:
        return None
    if isinstance(value, Mapping):
        return _fields_from(HumanContact, "HumanContact", value)
    return value  # __post_init__ names the valid types


def _world_from(value: object) -> object:
    if value is True:
        return PegInHole()
    if value is False or value is None:
        return None
    if isinstance(value, Mapping):
        try:
            return PegInHole.from_mapping(value)
        except ConfigError as exc:
            raise SimConfigError(f"SimConfig.world: {exc}") from exc
    return value  # __post_init__ names the valid types


def _check_footprints(table: Table, world: PegInHole) -> None:
    """The stand and the block stand on the table, inside its top."""
    for name, xy, size in (
        ("stand", world.stand_xy, world.stand_size),
        ("block", world.block_xy, world.block_size),
    ):
        for axis in (0, 1):
            low = table.center[axis] - table.size[axis] / 2
            high = table.center[axis] + table.size[axis] / 2
            if xy[axis] - size[axis] / 2 < low or xy[axis] + size[axis] / 2 > high:
                raise SimConfigError(
                    f"SimConfig.world: the {name} at {list(xy)} (size {list(size[:2])}) is off "
                    f"the table, whose top spans x {table.center[0] - table.size[0] / 2:g}.."
                    f"{table.center[0] + table.size[0] / 2:g}, y "
                    f"{table.center[1] - table.size[1] / 2:g}.."
                    f"{table.center[1] + table.size[1] / 2:g} m"
                )


def _table_from(value: object) -> object:
    if value is True:
        return Table()
    if value is False or value is None:
        return None
    if isinstance(value, Mapping):
        return _fields_from(Table, "Table", value)
    return value  # __post_init__ names the valid types

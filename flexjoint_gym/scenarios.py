"""Scenarios: frozen, validated specifications of everything an episode is made of.

A :class:`Scenario` holds the plant parameters, the reference, the disturbance, the
initial state, the torque scale, the timing, the noise and the reward weights. The
named scenarios are presets; each keyword of ``gym.make("FlexibleJoint-v0", ...)`` other
than ``scenario`` and ``render_mode`` overrides the field of the same name
(:meth:`Scenario.with_overrides`). The runaway bounds ``angle_limit`` and
``velocity_limit`` are not env keywords: set them on a :class:`Scenario`
(``dataclasses.replace``) and pass that as ``scenario``.

=========================  ====================================================================
name                       what it is
=========================  ====================================================================
``tracking`` (default)     random sine reference each episode, A ∈ [0.1, 1] rad, f ∈ [0.1, 1] Hz;
                           random band-limited disturbance, D = 0.4 rad/s²; small random x0;
                           |u| ≤ 100 N·m
``paper-regulation``       the paper's regulation: x0 = [0.3, 0.5, 0.3, 0.5], d = 0.4 sin 3t,
                           xd = 0, 10 s
``paper-tracking-0.5hz``   xd = A sin(2π f t), A = 1 rad, f = 0.5 Hz; the paper's x0 and d
``paper-tracking-1hz``     the same at f = 1 Hz
``paper-tracking-5hz``     the same at f = 5 Hz, above the joint resonance (≈ 2.3 Hz); the torque
                           scale and runaway bounds are widened for the violent transient
``hardware-like``          ``tracking`` with a real testbed's non-idealities (Quanser SRV02):
                           motor Coulomb friction, one sample of delay, the armature's lag,
                           4096-count encoders, velocities by backward difference
=========================  ====================================================================
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexjoint_gym import multisine as ms
from flexjoint_gym.disturbances import RandomDisturbance, SineDisturbance, from_spec
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.nonidealities import VelocityMeasurement
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.references import Constant, RandomSine, Sine
from flexjoint_gym.reward import RewardWeights
from flexjoint_gym.validation import (
    _is_text,
    _show,
    check_array,
    check_choice,
    check_enum,
    check_instance,
    check_int,
    check_keywords,
    check_real,
    check_real_array,
)

PAPER_X0 = (0.3, 0.5, 0.3, 0.5)


@dataclass(frozen=True)
class InitialState:
    """Initial state drawn uniformly from the box ``[low, high]`` (fixed when ``low == high``).

    Attributes:
        low: lower corner ``(x1, x2, x3, x4)`` [rad, rad/s, rad, rad/s].
        high: upper corner, element-wise ``>= low``.
    """

    low: tuple[float, float, float, float]
    high: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        low = check_array("InitialState", "low", self.low, (4,), what="(x1, x2, x3, x4)")
        high = check_array("InitialState", "high", self.high, (4,), what="(x1, x2, x3, x4)")
        if np.any(low > high):
            raise ValueError(
                f"InitialState.high must be >= low element-wise, got low={low.tolist()} high={high.tolist()}"
            )
        object.__setattr__(self, "low", tuple(float(v) for v in low))
        object.__setattr__(self, "high", tuple(float(v) for v in high))

    @classmethod
    def fixed(cls, x0) -> InitialState:
        """The same initial state every episode."""
        x0 = tuple(np.asarray(x0, dtype=float).reshape(-1))
        return cls(x0, x0)

    @classmethod
    def around(cls, half_width: float, center=(0.0, 0.0, 0.0, 0.0)) -> InitialState:
        """Uniform in ``center ± half_width`` on every state."""
        c = np.asarray(center, dtype=float)
        return cls(tuple(c - half_width), tuple(c + half_width))

    @functools.cached_property
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.array(self.low)
        return low, np.array(self.high) - low

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One initial state, ``(4,)`` float64 (``rng.uniform(low, high)``, bit for bit)."""
        return ms.uniform_between(rng, *self._bounds)

    def sample_many(self, rngs) -> np.ndarray:
        """``sample(g)`` for each generator of ``rngs``: ``(len(rngs), 4)``."""
        return ms.uniform_between(rngs, *self._bounds)


_PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(FlexibleJointParams))


@dataclass(frozen=True)
class ParamRandomization:
    """Per-episode domain randomization of the plant parameters.

    Each named field is drawn uniformly in ``nominal · [1 − r, 1 + r]`` at every reset,
    e.g. ``ParamRandomization({"k": 0.2, "J": 0.1})``. The drawn values are reported in
    the ``info`` of ``reset`` under ``"params"``.

    Attributes:
        relative: field name → relative half-range r, with 0 ≤ r < 1.
    """

    relative: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        items = dict(self.relative)
        checked = []
        for name, r in items.items():
            check_choice("ParamRandomization", "relative key", name, _PARAM_FIELDS)
            checked.append((name, check_real("ParamRandomization", f"relative[{name!r}]", r, low=0.0, high=1.0)))
        object.__setattr__(self, "relative", tuple(sorted(checked)))

    def __bool__(self) -> bool:
        return len(self.relative) > 0

    def sample(self, nominal: FlexibleJointParams, rng: np.random.Generator) -> dict[str, float]:
        """The drawn values of the randomized fields (empty when nothing is randomized)."""
        return {name: float(getattr(nominal, name)) * (1.0 + rng.uniform(-r, r)) for name, r in self.relative}


class EffectDraw(ChoiceEnum):
    """How :class:`EffectRandomization` draws an effect at each reset."""

    UNIFORM = "uniform"  #: a real number uniform in [low, high]
    INTEGERS = "integers"  #: an integer of low, low + 1, ..., high, each equally likely
    CHOICE = "choice"  #: one of a list of values, each entry equally likely


#: The effects :class:`EffectRandomization` draws, how, their unit, and their largest value.
EFFECT_DRAWS: dict[str, tuple[EffectDraw, str]] = {
    "link_coulomb_friction": (EffectDraw.UNIFORM, "N·m"),
    "motor_coulomb_friction": (EffectDraw.UNIFORM, "N·m"),
    "input_delay": (EffectDraw.INTEGERS, "control periods"),
    "torque_lag": (EffectDraw.UNIFORM, "s"),
    "encoder_counts": (EffectDraw.CHOICE, "counts/rev, 0: exact angles"),
}
RANDOMIZED_EFFECTS = tuple(EFFECT_DRAWS)


@dataclass(frozen=True)
class EffectRandomization:
    """Per-episode draws of a real arm's effects (docs/model.md, "Randomized effects").

    At every reset each named effect is drawn from the copy's own random stream and replaces the
    scenario's value of that field for the episode::

        EffectRandomization({"motor_coulomb_friction": (0.0, 7.5), "input_delay": (0, 2),
                             "torque_lag": (0.0, 0.02), "encoder_counts": (1024, 4096, 0)})

    * ``link_coulomb_friction``, ``motor_coulomb_friction`` [N·m] and ``torque_lag`` [s]: a
      ``(low, high)`` pair, the value uniform in [low, high];
    * ``input_delay`` [control periods]: a ``(low, high)`` pair of integers, each of
      low, low + 1, ..., high equally likely;
    * ``encoder_counts`` [counts per revolution]: a list of choices, each entry equally likely
      (0: the angles are read exactly; repeating an entry weighs it).

    The effects not named keep the scenario's values. The drawn values are reported in the
    ``info`` of ``reset`` under ``"effects"``.

    Attributes:
        ranges: effect name → its ``(low, high)`` range, or its choices (``encoder_counts``).
    """

    ranges: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        owner = "EffectRandomization"
        if not isinstance(self.ranges, (Mapping, tuple)):
            raise TypeError(
                f"{owner}.ranges must be a dict of effect name -> range (effect_randomization), "
                f"got {type(self.ranges).__name__}: {_show(self.ranges)}"
            )
        checked = []
        for name, value in dict(self.ranges).items():
            check_choice(owner, "ranges key", name, RANDOMIZED_EFFECTS)
            checked.append((name, _check_effect_range(owner, name, value)))
        object.__setattr__(self, "ranges", tuple(sorted(checked)))

    def __bool__(self) -> bool:
        return len(self.ranges) > 0

    def __contains__(self, name: str) -> bool:
        return any(n == name for n, _ in self.ranges)

    def get(self, name: str) -> tuple | None:
        """The range (or the choices) of ``name``, or None when it is not randomized."""
        return next((value for n, value in self.ranges if n == name), None)

    def largest(self, name: str, default: float) -> float:
        """The largest value ``name`` can be drawn at (``default``, the scenario's, when it is not randomized)."""
        value = self.get(name)
        return default if value is None else max(value)

    def sample(self, rng: np.random.Generator) -> dict[str, float | int]:
        """The drawn value of each randomized effect, in the order of their names (empty when none is).

        ``low + (high − low) U`` for a range (``rng.uniform``), ``rng.integers(low, high + 1)`` for
        the delay, ``choices[rng.integers(len(choices))]`` for the encoders: one draw per effect.
        """
        drawn: dict[str, float | int] = {}
        for name, value in self.ranges:
            kind = EFFECT_DRAWS[name][0]
            if kind is EffectDraw.UNIFORM:
                drawn[name] = float(rng.uniform(value[0], value[1]))
            elif kind is EffectDraw.INTEGERS:
                drawn[name] = int(rng.integers(value[0], value[1] + 1))
            else:
                drawn[name] = value[int(rng.integers(len(value)))]
        return drawn


def _check_effect_range(owner: str, name: str, value: Any) -> tuple:
    """``value`` as the range (a pair) or the choices (a tuple) of effect ``name``, or ValueError naming both."""
    kind, unit = EFFECT_DRAWS[name]
    where = f"ranges[{name!r}]"
    if kind is EffectDraw.CHOICE:
        valid = f"a non-empty list of integers >= 0 and <= {MAX_ENCODER_COUNTS} [{unit}]"
        if _is_text(value) or isinstance(value, Mapping) or not isinstance(value, (list, tuple, np.ndarray)):
            raise ValueError(f"{owner}.{where} must be {valid}, got {_show(value)}")
        if len(value) == 0:
            raise ValueError(f"{owner}.{where} must be {valid}, got {_show(value)}")
        return tuple(check_int(owner, f"{where}[{i}]", v, low=0, high=MAX_ENCODER_COUNTS) for i, v in enumerate(value))
    if (
        _is_text(value)
        or isinstance(value, Mapping)
        or not isinstance(value, (list, tuple, np.ndarray))
        or len(value) != 2
    ):
        raise ValueError(f"{owner}.{where} must be a (low, high) pair [{unit}], got {_show(value)}")
    if kind is EffectDraw.INTEGERS:
        lo, hi = (check_int(owner, f"{where}[{i}]", v, low=0, high=MAX_INPUT_DELAY) for i, v in enumerate(value))
    else:
        lo, hi = (
            check_real(owner, f"{where}[{i}]", v, low=0.0, high=MAX_BOUND, high_strict=False)
            for i, v in enumerate(value)
        )
    if lo > hi:
        raise ValueError(f"{owner}.{where} must have low <= high [{unit}], got {_show(value)}")
    return (lo, hi)


@dataclass(frozen=True)
class Scenario:
    """Everything that defines an episode of ``FlexibleJoint-v0``.

    Attributes:
        name: a label, for logs and plots.
        reference: the link-angle reference (see :mod:`flexjoint_gym.references`).
        disturbance: the disturbance on the motor acceleration (:mod:`flexjoint_gym.disturbances`).
        initial_state: the initial state distribution.
        params: the plant's nominal parameters.
        max_torque: torque scale [N·m]: u = max_torque · a, |a| ≤ 1.
        episode_seconds: episode duration [s]; the time limit truncates there, whatever ``dt``.
        dt: control period [s]; the action is held over it.
        substeps: RK4 steps per control period.
        param_randomization: per-episode parameter draws.
        observation_noise: std of the Gaussian noise added to each observed state
            (x1, x2, x3, x4) [rad, rad/s, rad, rad/s].
        reward_weights: see :mod:`flexjoint_gym.reward`.
        angle_limit: |x1| or |x3| beyond it [rad] terminates the episode (runaway).
        velocity_limit: |x2| or |x4| beyond it [rad/s] terminates the episode (runaway).

    The non-idealities of a real arm (docs/model.md), each off by default:

    Attributes:
        link_coulomb_friction: Coulomb friction on the link, F_l [N·m] (smoothed: F_l tanh(x2 / v_s)).
        motor_coulomb_friction: Coulomb friction on the motor, F_m [N·m] (F_m tanh(x4 / v_s)).
        friction_velocity_scale: v_s [rad/s] of the smoothed sign.
        input_delay: control periods d between an action and its torque: action k acts over step
            k + d; the first d steps apply zero torque.
        torque_lag: time constant τ [s] of the first-order lag from command to torque (0: none).
        torque_slew_rate: the largest |du/dt| of the torque [N·m/s] (``math.inf``: no limit).
        encoder_counts: counts per revolution of the link and motor encoders (0: exact angles).
        velocity_measurement: ``"exact"``, or ``"backward-difference"`` of the read angles.
        effect_randomization: per-episode draws of the frictions, the delay, the lag and the encoders'
            resolution (:class:`EffectRandomization`); a drawn effect replaces its field's value.
    """

    name: str
    reference: Any
    disturbance: Any
    initial_state: InitialState
    params: FlexibleJointParams = FlexibleJointParams()
    max_torque: float = 100.0
    episode_seconds: float = 10.0
    dt: float = 0.01
    substeps: int = 2
    param_randomization: ParamRandomization = ParamRandomization()
    observation_noise: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    reward_weights: RewardWeights = RewardWeights()
    angle_limit: float = 8 * math.pi
    velocity_limit: float = 200.0
    link_coulomb_friction: float = 0.0
    motor_coulomb_friction: float = 0.0
    friction_velocity_scale: float = 0.05
    input_delay: int = 0
    torque_lag: float = 0.0
    torque_slew_rate: float = math.inf
    encoder_counts: int = 0
    velocity_measurement: VelocityMeasurement = VelocityMeasurement.EXACT
    effect_randomization: EffectRandomization = EffectRandomization()

    def __post_init__(self) -> None:
        for attr, needs in (("reference", ("sample", "evaluate", "bounds")), ("disturbance", ("sample", "evaluate"))):
            obj = getattr(self, attr)
            if not all(hasattr(obj, n) for n in needs):
                raise TypeError(f"Scenario.{attr} must provide {needs}, got {obj!r}")
        for attr, cls in (
            ("initial_state", InitialState),
            ("params", FlexibleJointParams),
            ("param_randomization", ParamRandomization),
            ("reward_weights", RewardWeights),
            ("effect_randomization", EffectRandomization),
        ):
            check_instance("Scenario", attr, getattr(self, attr), cls)
        if self.params.batch_size is not None:
            raise ValueError("Scenario.params must hold scalars; use param_randomization for per-episode variation")
        for attr in ("max_torque", "episode_seconds", "dt"):
            object.__setattr__(self, attr, check_real("Scenario", attr, getattr(self, attr), low=0.0, strict=True))
        for attr in ("angle_limit", "velocity_limit"):  # observation bounds: finite in float32
            value = check_real(
                "Scenario", attr, getattr(self, attr), low=0.0, strict=True, high=MAX_BOUND, high_strict=False
            )
            object.__setattr__(self, attr, value)
        object.__setattr__(self, "substeps", check_int("Scenario", "substeps", self.substeps, low=1, high=1000))
        if self.dt > self.episode_seconds:
            raise ValueError(f"Scenario.dt must be <= episode_seconds ({self.episode_seconds} s), got {self.dt}")
        object.__setattr__(self, "observation_noise", _check_noise(self.observation_noise))
        _check_nonidealities(self)
        _check_initial_state(self)
        _check_episode_size(self)
        _check_integrator(self)

    @property
    def n_steps(self) -> int:
        """Steps per episode: ``episode_seconds / dt``, rounded up."""
        return max(1, math.ceil(self.episode_seconds / self.dt - 1e-9))

    @property
    def has_noise(self) -> bool:
        return any(s > 0.0 for s in self.observation_noise)

    @property
    def has_friction(self) -> bool:
        """Whether the link or the motor has Coulomb friction (in some episode, when it is randomized)."""
        return self.max_coulomb_friction != (0.0, 0.0)

    @property
    def max_coulomb_friction(self) -> tuple[float, float]:
        """The largest Coulomb friction ``(F_l, F_m)`` [N·m] of any episode (the randomization's high ends)."""
        fx = self.effect_randomization
        return (
            fx.largest("link_coulomb_friction", self.link_coulomb_friction),
            fx.largest("motor_coulomb_friction", self.motor_coulomb_friction),
        )

    @property
    def max_input_delay(self) -> int:
        """The longest input delay [control periods] of any episode."""
        return self.effect_randomization.largest("input_delay", self.input_delay)

    @property
    def has_actuator_dynamics(self) -> bool:
        """Whether the torque lags its command or its rate is limited (the torque varies within a step)."""
        lag = self.effect_randomization.largest("torque_lag", self.torque_lag)
        return lag > 0.0 or not math.isinf(self.torque_slew_rate)

    @property
    def encoder_choices(self) -> tuple[int, ...]:
        """The encoder resolutions [counts/rev] an episode may have (0: exact angles)."""
        return self.effect_randomization.get("encoder_counts") or (self.encoder_counts,)

    @property
    def has_sensors(self) -> bool:
        """Whether the observed state is an encoder reading or a velocity estimate, not the state (plus noise)."""
        return any(self.encoder_choices) or self.velocity_measurement is VelocityMeasurement.BACKWARD_DIFFERENCE

    def nonidealities(self) -> dict[str, Any]:
        """The non-idealities this scenario enables: field name → value (empty when every effect is off)."""
        on = {f: getattr(self, f) for f in NONIDEALITY_FIELDS if getattr(self, f) != _IDEAL[f]}
        if not self.has_friction:
            on.pop("friction_velocity_scale", None)  # a scale of no friction changes nothing
        if self.effect_randomization:
            on["effect_randomization"] = dict(self.effect_randomization.ranges)
        return on

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with the given fields replaced; ``None`` values are ignored.

        Convenient forms are converted: an array-like ``initial_state`` becomes a fixed
        :class:`InitialState`, a dict ``reward_weights``, ``param_randomization`` or
        ``effect_randomization`` becomes the dataclass, a plain ``disturbance``
        (:func:`flexjoint_gym.disturbances.from_spec`, e.g. ``{"random": {"bound": 0.8}}``) the disturbance,
        a scalar ``observation_noise`` applies to all four states.
        """
        changes = {k: v for k, v in overrides.items() if v is not None}
        fields = [f.name for f in dataclasses.fields(self)]
        for name in changes:
            if name not in fields:
                raise TypeError(f"Scenario.with_overrides: unknown field {name!r}; the fields are {fields}")
        if "initial_state" in changes and not isinstance(changes["initial_state"], InitialState):
            x0 = check_array("Scenario", "initial_state", changes["initial_state"], (4,), what="(x1, x2, x3, x4)")
            changes["initial_state"] = InitialState.fixed(x0)
        if isinstance(changes.get("reward_weights"), Mapping):
            weights = [f.name for f in dataclasses.fields(RewardWeights)]
            check_keywords("reward_weights", changes["reward_weights"], weights, what="weight")
            changes["reward_weights"] = RewardWeights(**changes["reward_weights"])
        if "disturbance" in changes:
            changes["disturbance"] = from_spec(changes["disturbance"])
        if isinstance(changes.get("param_randomization"), Mapping):
            changes["param_randomization"] = ParamRandomization(changes["param_randomization"])
        if isinstance(changes.get("effect_randomization"), Mapping):
            changes["effect_randomization"] = EffectRandomization(changes["effect_randomization"])
        if "observation_noise" in changes:
            changes["observation_noise"] = _check_noise(changes["observation_noise"])
        return dataclasses.replace(self, **changes)


#: The largest runaway limit and observation-noise std: the observation bounds stay finite in float32.
MAX_BOUND = 1e30
#: The memory an episode's tables may take (the reference, the disturbance at every stage time,
#: the observations and their noise, tabulated at reset).
MAX_EPISODE_BYTES = 2**30
#: Bytes of those tables per control step and per disturbance stage time (Python floats and
#: tuples in the single environment: an upper estimate).
_BYTES_PER_STEP = 5 * 8 + 200 + 9 * 4 + 4 * 4
_BYTES_PER_STAGE = 32 + 16 * 8
#: The RK4 rule: h · ω_max must not exceed this, with h = dt / substeps (see _check_integrator).
MAX_STEP_TIMES_FREQUENCY = 0.25


#: The fields of the non-idealities, and the value of each that turns it off.
_IDEAL: dict[str, Any] = {
    "link_coulomb_friction": 0.0,
    "motor_coulomb_friction": 0.0,
    "friction_velocity_scale": 0.05,
    "input_delay": 0,
    "torque_lag": 0.0,
    "torque_slew_rate": math.inf,
    "encoder_counts": 0,
    "velocity_measurement": VelocityMeasurement.EXACT,
}
NONIDEALITY_FIELDS = tuple(_IDEAL)
#: The largest input delay [control periods] and encoder resolution [counts per revolution].
MAX_INPUT_DELAY = 10_000
MAX_ENCODER_COUNTS = 2**32


def _check_nonidealities(sc: Scenario) -> None:
    """Validate and normalize the non-idealities' fields (docs/model.md)."""
    owner = "Scenario"
    for name in ("link_coulomb_friction", "motor_coulomb_friction", "torque_lag"):
        value = check_real(owner, name, getattr(sc, name), low=0.0, high=MAX_BOUND, high_strict=False)
        object.__setattr__(sc, name, value)
    scale = check_real(owner, "friction_velocity_scale", sc.friction_velocity_scale, low=0.0, strict=True)
    object.__setattr__(sc, "friction_velocity_scale", scale)
    rate = sc.torque_slew_rate
    if not (isinstance(rate, (int, float, np.floating, np.integer)) and not isinstance(rate, (bool, np.bool_))):
        rate = None
    if rate is None or not rate > 0.0:  # NaN, a non-number or a rate <= 0
        raise ValueError(
            f"Scenario.torque_slew_rate must be a real number > 0 [N·m/s] (math.inf: no limit), "
            f"got {_show(sc.torque_slew_rate)}"
        )
    try:
        rate = float(rate)
    except OverflowError:  # an integer beyond the float range: no limit
        rate = math.inf
    object.__setattr__(sc, "torque_slew_rate", rate)
    delay = check_int(owner, "input_delay", sc.input_delay, low=0, high=MAX_INPUT_DELAY)
    object.__setattr__(sc, "input_delay", delay)
    counts = check_int(owner, "encoder_counts", sc.encoder_counts, low=0, high=MAX_ENCODER_COUNTS)
    object.__setattr__(sc, "encoder_counts", counts)
    mode = check_enum(owner, "velocity_measurement", sc.velocity_measurement, VelocityMeasurement)
    object.__setattr__(sc, "velocity_measurement", mode)


def _check_noise(value: Any) -> tuple[float, float, float, float]:
    """``observation_noise`` as 4 floats: one number (for all four states) or 4, each in [0, MAX_BOUND]."""
    noise = check_real_array("Scenario", "observation_noise", value, low=0.0, max_ndim=1)
    if noise.shape not in ((), (4,)):
        raise ValueError(f"Scenario.observation_noise must be one number or 4 numbers, got shape {noise.shape}")
    if np.any(noise > MAX_BOUND):
        raise ValueError(
            f"Scenario.observation_noise must be <= {MAX_BOUND:g} (the observation bounds must stay finite "
            f"in float32), got {float(np.max(noise))!r}"
        )
    return tuple(float(v) for v in np.broadcast_to(noise, (4,)))


def _check_initial_state(sc: Scenario) -> None:
    """The initial-state box must lie inside the runaway limits (a start outside would terminate at once)."""
    limits = np.array([sc.angle_limit, sc.velocity_limit, sc.angle_limit, sc.velocity_limit])
    low, high = np.array(sc.initial_state.low), np.array(sc.initial_state.high)
    if np.any(np.abs(low) > limits) or np.any(np.abs(high) > limits):
        raise ValueError(
            f"Scenario.initial_state must lie within the runaway limits (|x1|, |x3| <= angle_limit = "
            f"{sc.angle_limit:g} rad, |x2|, |x4| <= velocity_limit = {sc.velocity_limit:g} rad/s), "
            f"got low={low.tolist()} high={high.tolist()}"
        )


def episode_bytes(n_steps: int, substeps: int) -> int:
    """An upper estimate of the memory [bytes] of one episode's tables in the single environment."""
    return n_steps * _BYTES_PER_STEP + (2 * substeps * n_steps + 1) * _BYTES_PER_STAGE


def _check_episode_size(sc: Scenario) -> None:
    """Refuse an episode whose tables would not fit in MAX_EPISODE_BYTES (dt = 1e-9 would need 298 GiB)."""
    n = sc.episode_seconds / sc.dt
    if n < 2**53 and episode_bytes(sc.n_steps, sc.substeps) <= MAX_EPISODE_BYTES:
        return
    per_step = _BYTES_PER_STEP + 2 * sc.substeps * _BYTES_PER_STAGE
    max_steps = MAX_EPISODE_BYTES // per_step
    raise ValueError(
        f"Scenario.episode_seconds / dt must be <= {max_steps} steps at substeps = {sc.substeps} (an episode's "
        f"tables must fit in {MAX_EPISODE_BYTES / 2**30:g} GiB), got {sc.episode_seconds!r} / {sc.dt!r} = {n:.4g} "
        f"steps, which would take {n * per_step / 2**30:.3g} GiB"
    )


def fastest_mode(
    params: FlexibleJointParams,
    randomization: ParamRandomization | None = None,
    coulomb: tuple[float, float] = (0.0, 0.0),
    velocity_scale: float = 1.0,
) -> float:
    """A bound ω_max [rad/s] on the plant's fastest mode, over every randomized plant.

    ω_max = sqrt(a + k/I + k/J) + (c_l + F_l/v_s)/I + (c_m + F_m/v_s)/J, with a = m g l / I, at
    the corner of the randomization that makes each term largest: the undamped frequencies of the
    linearization (at any angle) are at most sqrt(a + k/I + k/J), and the damping adds at most
    c_l/I + c_m/J to the eigenvalues' magnitude; the smoothed Coulomb friction F tanh(v / v_s)
    (``coulomb = (F_l, F_m)`` [N·m]) is at most as steep as a damping F / v_s.
    """
    rel = dict(randomization.relative) if randomization else {}

    def worst(name: str, up: bool) -> float:
        r = rel.get(name, 0.0)
        return float(getattr(params, name)) * ((1.0 + r) if up else (1.0 - r))

    m, g, l, k = (worst(n, True) for n in ("m", "g", "l", "k"))
    inertia_link, inertia_motor = worst("I", False), worst("J", False)
    damping = worst("link_damping", True) / inertia_link + worst("motor_damping", True) / inertia_motor
    if coulomb[0] or coulomb[1]:
        damping += (coulomb[0] / inertia_link + coulomb[1] / inertia_motor) / velocity_scale
    return math.sqrt(m * g * l / inertia_link + k / inertia_link + k / inertia_motor) + damping


def _check_integrator(sc: Scenario) -> None:
    """RK4 must resolve the plant's fastest mode: h · ω_max <= MAX_STEP_TIMES_FREQUENCY, h = dt / substeps.

    At h · ω = 0.25 classical RK4 keeps all but (h ω)⁶ / 72 ≈ 3e-6 of an undamped oscillation's
    energy per step; at k = 1e5 and the default dt and substeps (h ω ≈ 2.2) it keeps 2.45e-5 of it
    after 10 s: silently wrong physics. The message names the substeps that would serve.
    """
    coulomb = sc.max_coulomb_friction  # the largest friction any episode draws
    omega = fastest_mode(sc.params, sc.param_randomization, coulomb, sc.friction_velocity_scale)
    if not math.isfinite(omega):  # finite fields whose products overflow, e.g. m = l = 1e154
        p = sc.params
        raise ValueError(
            f"Scenario.params must give the plant a finite fastest mode sqrt(m g l / I + k / I + k / J) + "
            f"c_l / I + c_m / J (+ the Coulomb frictions' F / (v_s I), F / (v_s J); over the randomized plants), "
            f"got an overflow with m={p.m!r}, g={p.g!r}, l={p.l!r}, k={p.k!r}, I={p.I!r}, J={p.J!r}"
        )
    h = sc.dt / sc.substeps
    if h * omega <= MAX_STEP_TIMES_FREQUENCY:
        return
    need = math.ceil(sc.dt * omega / MAX_STEP_TIMES_FREQUENCY)
    advice = f"substeps >= {need}" if need <= 1000 else f"dt <= {1000 * MAX_STEP_TIMES_FREQUENCY / omega:.3g} s"
    raise ValueError(
        f"Scenario.substeps must be >= {need} for this plant and dt = {sc.dt!r} s (RK4 needs h * omega_max <= "
        f"{MAX_STEP_TIMES_FREQUENCY} with h = dt / substeps; omega_max = {omega:.4g} rad/s is the plant's fastest "
        f"mode), got {sc.substeps}: use {advice}"
    )


class ScenarioName(ChoiceEnum):
    """The named scenarios."""

    TRACKING = "tracking"
    PAPER_REGULATION = "paper-regulation"
    PAPER_TRACKING_0_5HZ = "paper-tracking-0.5hz"
    PAPER_TRACKING_1HZ = "paper-tracking-1hz"
    PAPER_TRACKING_5HZ = "paper-tracking-5hz"
    HARDWARE_LIKE = "hardware-like"


def paper_tracking(frequency: float, amplitude: float = 1.0) -> Scenario:
    """The paper's tracking experiment: xd = A sin(2π f t), x0 = [0.3, 0.5, 0.3, 0.5], d = 0.4 sin 3t.

    The paper gives no torque limit; the torque scale is set above the peak that the
    corrected SMC demands (62.5 N·m at 1 Hz, A = 1; about 5.2e4 N·m at 5 Hz), and at
    frequencies above 2 Hz the runaway bounds are widened because the link winds
    many turns before the SMC locks on.
    """
    fast = frequency > 2.0
    return Scenario(
        name=f"paper-tracking-{frequency:g}hz" + ("" if amplitude == 1.0 else f"-A{amplitude:g}"),
        reference=Sine(amplitude=amplitude, frequency=frequency),
        disturbance=SineDisturbance(amplitude=0.4, angular_frequency=3.0),
        initial_state=InitialState.fixed(PAPER_X0),
        max_torque=1.0e5 if fast else 100.0,
        angle_limit=1.0e4 if fast else 8 * math.pi,
        velocity_limit=1.0e5 if fast else 200.0,
    )


#: The Quanser SRV02 servo (the drive of the Rotary Flexible Joint), from its user manual (docs/model.md).
SRV02_ENCODER_COUNTS = 4096  # counts/rev, SRV02-E (US Digital S1, quadrature)
SRV02_ARMATURE_TIME_CONSTANT = 0.18e-3 / 2.6  # L_m / R_m [s]: 0.18 mH over 2.6 ohm
SRV02_SLEW_PER_SECOND = (6.0 / 0.18e-3) / 1.0  # V_nom / L_m over I_max [1/s]: the current's rate per its limit
#: Coulomb friction over the continuous torque limit of a coreless DC micromotor (a Faulhaber 1331 SR
#: datasheet: 0.12 mN·m of 3.2 mN·m); the SRV02 manual gives none (docs/model.md).
MOTOR_FRICTION_FRACTION = 0.12 / 3.2


def hardware_like(base: Scenario) -> Scenario:
    """``base`` (the paper's plant, torque scale and reference) with a real testbed's non-idealities.

    Each effect is the testbed's, in terms that transfer to the paper's plant: the motor's Coulomb
    friction as the same fraction of the torque limit, one sample of input delay, the armature's
    time constant as the torque lag, its current slew as the same fraction of the torque limit per
    second, and the testbed's 4096-count encoders with velocities by backward difference. Four RK4
    substeps resolve the friction's smoothed sign (``_check_integrator``).
    """
    return dataclasses.replace(
        base,
        name="hardware-like",
        substeps=4,
        motor_coulomb_friction=MOTOR_FRICTION_FRACTION * base.max_torque,
        input_delay=1,
        torque_lag=SRV02_ARMATURE_TIME_CONSTANT,
        torque_slew_rate=SRV02_SLEW_PER_SECOND * base.max_torque,
        encoder_counts=SRV02_ENCODER_COUNTS,
        velocity_measurement=VelocityMeasurement.BACKWARD_DIFFERENCE,
    )


_TRACKING = Scenario(
    name="tracking",
    reference=RandomSine(amplitude=(0.1, 1.0), frequency=(0.1, 1.0)),
    disturbance=RandomDisturbance(bound=0.4),
    initial_state=InitialState.around(0.05),
)

SCENARIOS: dict[ScenarioName, Scenario] = {
    ScenarioName.TRACKING: _TRACKING,
    ScenarioName.PAPER_REGULATION: Scenario(
        name="paper-regulation",
        reference=Constant(0.0),
        disturbance=SineDisturbance(amplitude=0.4, angular_frequency=3.0),
        initial_state=InitialState.fixed(PAPER_X0),
    ),
    ScenarioName.PAPER_TRACKING_0_5HZ: paper_tracking(0.5),
    ScenarioName.PAPER_TRACKING_1HZ: paper_tracking(1.0),
    ScenarioName.PAPER_TRACKING_5HZ: paper_tracking(5.0),
    ScenarioName.HARDWARE_LIKE: hardware_like(_TRACKING),
}


#: How the error messages of the environments' keywords name them.
KEYWORD_OWNER = "FlexibleJoint-v0"


def resolve_scenario(scenario: str | ScenarioName | Scenario, arguments: Mapping[str, Any]) -> Scenario:
    """The scenario with those of ``arguments`` that name a :class:`Scenario` field applied.

    The environments pass their keyword arguments (``locals()``), whose names are the
    scenario's field names; ``None`` means "keep the scenario's value". A bad value raises the
    check's ``ValueError`` or ``TypeError``, reworded to name the keyword given (see
    :func:`keyword_error`).
    """
    fields = {f.name for f in dataclasses.fields(Scenario)} - {"name"}
    base = get_scenario(scenario)
    given = {k: v for k, v in arguments.items() if k in fields and v is not None}
    try:
        return base.with_overrides(**given)
    except (TypeError, ValueError) as err:
        raise keyword_error(err, given) from None


def keyword_error(err: Exception, given: Mapping[str, Any]) -> Exception:
    """``err``, of the same type, with a message that names the keywords the user gave.

    The keywords are those the message mentions (all of them if it mentions none), and the
    scenario's own field names lose their ``Scenario.`` prefix::

        FlexibleJoint-v0 keyword dt=0.1: substeps must be >= 6 for this plant and dt = 0.1 s (...), got 2: ...
    """
    text = str(err)
    named = [k for k in given if re.search(rf"\b{re.escape(k)}\b", text)] or list(given)
    shown = ", ".join(f"{k}={_show(given[k])}" for k in named)
    detail = re.sub(r"\bScenario\.(?=\w)", "", text)
    what = "keyword" if len(named) == 1 else "keywords"
    try:
        return type(err)(f"{KEYWORD_OWNER} {what} {shown}: {detail}")
    except TypeError:  # an exception class that takes other arguments: keep it as it is
        return err


def get_scenario(scenario: str | ScenarioName | Scenario) -> Scenario:
    """The named preset (or the :class:`Scenario` itself). An unknown name raises ``ValueError``."""
    if isinstance(scenario, Scenario):
        return scenario
    try:
        return SCENARIOS[check_enum(None, "scenario", scenario, ScenarioName)]
    except ValueError as err:
        raise ValueError(f"unknown scenario {scenario!r}: {err}") from None

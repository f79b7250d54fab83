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
=========================  ====================================================================
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from flexjoint_gym import multisine as ms
from flexjoint_gym.disturbances import RandomDisturbance, SineDisturbance
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.references import Constant, RandomSine, Sine
from flexjoint_gym.reward import RewardWeights

PAPER_X0 = (0.3, 0.5, 0.3, 0.5)


def _finite_positive(owner: str, name: str, value: Any, *, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)
    ok = ok and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{owner}.{name} must be a finite number {bound}, got {value!r}")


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
        low, high = np.asarray(self.low, dtype=float), np.asarray(self.high, dtype=float)
        if low.shape != (4,) or high.shape != (4,):
            raise ValueError(
                f"initial_state: low and high must have 4 entries, got shapes {low.shape} and {high.shape}"
            )
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError(f"initial_state must be finite, got low={low.tolist()} high={high.tolist()}")
        if np.any(low > high):
            raise ValueError(
                f"initial_state: low must be <= high element-wise, got low={low.tolist()} high={high.tolist()}"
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
        for name, r in items.items():
            if name not in _PARAM_FIELDS:
                raise ValueError(f"param_randomization: unknown parameter {name!r}; valid names are {_PARAM_FIELDS}")
            if not (isinstance(r, (int, float)) and math.isfinite(r) and 0.0 <= r < 1.0):
                raise ValueError(f"param_randomization[{name!r}] must be a relative range in [0, 1), got {r!r}")
        object.__setattr__(self, "relative", tuple(sorted((n, float(r)) for n, r in items.items())))

    def __bool__(self) -> bool:
        return len(self.relative) > 0

    def sample(self, nominal: FlexibleJointParams, rng: np.random.Generator) -> dict[str, float]:
        """The drawn values of the randomized fields (empty when nothing is randomized)."""
        return {name: float(getattr(nominal, name)) * (1.0 + rng.uniform(-r, r)) for name, r in self.relative}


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

    def __post_init__(self) -> None:
        for attr, needs in (("reference", ("sample", "evaluate", "bounds")), ("disturbance", ("sample", "evaluate"))):
            obj = getattr(self, attr)
            if not all(hasattr(obj, n) for n in needs):
                raise ValueError(f"Scenario.{attr} must provide {needs}, got {obj!r}")
        for attr, cls in (
            ("initial_state", InitialState),
            ("params", FlexibleJointParams),
            ("param_randomization", ParamRandomization),
            ("reward_weights", RewardWeights),
        ):
            if not isinstance(getattr(self, attr), cls):
                raise ValueError(f"Scenario.{attr} must be a {cls.__name__}, got {getattr(self, attr)!r}")
        if self.params.batch_size is not None:
            raise ValueError("Scenario.params must hold scalars; use param_randomization for per-episode variation")
        for attr in ("max_torque", "episode_seconds", "dt", "angle_limit", "velocity_limit"):
            _finite_positive("Scenario", attr, getattr(self, attr))
        if not (isinstance(self.substeps, (int, np.integer)) and 1 <= self.substeps <= 1000):
            raise ValueError(f"Scenario.substeps must be an integer in [1, 1000], got {self.substeps!r}")
        if self.dt > self.episode_seconds:
            raise ValueError(f"Scenario.dt ({self.dt} s) must not exceed episode_seconds ({self.episode_seconds} s)")
        noise = np.broadcast_to(np.asarray(self.observation_noise, dtype=float), (4,))
        if not (np.all(np.isfinite(noise)) and np.all(noise >= 0.0)):
            raise ValueError(f"Scenario.observation_noise must be finite and >= 0, got {self.observation_noise!r}")
        object.__setattr__(self, "observation_noise", tuple(float(v) for v in noise))
        object.__setattr__(self, "substeps", int(self.substeps))

    @property
    def n_steps(self) -> int:
        """Steps per episode: ``episode_seconds / dt``, rounded up."""
        return max(1, math.ceil(self.episode_seconds / self.dt - 1e-9))

    @property
    def has_noise(self) -> bool:
        return any(s > 0.0 for s in self.observation_noise)

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with the given fields replaced; ``None`` values are ignored.

        Convenient forms are converted: an array-like ``initial_state`` becomes a fixed
        :class:`InitialState`, a dict ``reward_weights`` or ``param_randomization`` becomes
        the dataclass, a scalar ``observation_noise`` applies to all four states.
        """
        changes = {k: v for k, v in overrides.items() if v is not None}
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise TypeError(f"unknown scenario field(s) {sorted(unknown)}")
        if "initial_state" in changes and not isinstance(changes["initial_state"], InitialState):
            changes["initial_state"] = InitialState.fixed(changes["initial_state"])
        if isinstance(changes.get("reward_weights"), Mapping):
            changes["reward_weights"] = RewardWeights(**changes["reward_weights"])
        if isinstance(changes.get("param_randomization"), Mapping):
            changes["param_randomization"] = ParamRandomization(changes["param_randomization"])
        if "observation_noise" in changes:
            changes["observation_noise"] = tuple(
                np.broadcast_to(np.asarray(changes["observation_noise"], dtype=float), (4,))
            )
        return dataclasses.replace(self, **changes)


class ScenarioName(str, Enum):
    """The named scenarios."""

    TRACKING = "tracking"
    PAPER_REGULATION = "paper-regulation"
    PAPER_TRACKING_0_5HZ = "paper-tracking-0.5hz"
    PAPER_TRACKING_1HZ = "paper-tracking-1hz"
    PAPER_TRACKING_5HZ = "paper-tracking-5hz"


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


SCENARIOS: dict[ScenarioName, Scenario] = {
    ScenarioName.TRACKING: Scenario(
        name="tracking",
        reference=RandomSine(amplitude=(0.1, 1.0), frequency=(0.1, 1.0)),
        disturbance=RandomDisturbance(bound=0.4),
        initial_state=InitialState.around(0.05),
    ),
    ScenarioName.PAPER_REGULATION: Scenario(
        name="paper-regulation",
        reference=Constant(0.0),
        disturbance=SineDisturbance(amplitude=0.4, angular_frequency=3.0),
        initial_state=InitialState.fixed(PAPER_X0),
    ),
    ScenarioName.PAPER_TRACKING_0_5HZ: paper_tracking(0.5),
    ScenarioName.PAPER_TRACKING_1HZ: paper_tracking(1.0),
    ScenarioName.PAPER_TRACKING_5HZ: paper_tracking(5.0),
}


def resolve_scenario(scenario: str | ScenarioName | Scenario, arguments: Mapping[str, Any]) -> Scenario:
    """The scenario with those of ``arguments`` that name a :class:`Scenario` field applied.

    The environments pass their keyword arguments (``locals()``), whose names are the
    scenario's field names; ``None`` means "keep the scenario's value".
    """
    fields = {f.name for f in dataclasses.fields(Scenario)} - {"name"}
    return get_scenario(scenario).with_overrides(**{k: v for k, v in arguments.items() if k in fields})


def get_scenario(scenario: str | ScenarioName | Scenario) -> Scenario:
    """The named preset (or the :class:`Scenario` itself). An unknown name raises ``ValueError``."""
    if isinstance(scenario, Scenario):
        return scenario
    try:
        return SCENARIOS[ScenarioName(scenario)]
    except ValueError:
        valid = [s.value for s in ScenarioName]
        raise ValueError(f"unknown scenario {scenario!r}; valid scenarios are {valid}") from None

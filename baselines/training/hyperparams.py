"""Hyperparameter files in rl-zoo3's format, read by ``flexjoint train`` and by the zoo alike.

A file maps an env id to a block, as rl-baselines3-zoo's ``hyperparams/<algo>.yml`` do. The
project's own settings are written with the zoo's own mechanisms, so that this runs unchanged
on every file in ``baselines/hyperparams/``::

    python -m rl_zoo3.train --algo ppo --env FlexibleJoint-v0 --gym-packages flexjoint_gym \\
        -conf baselines/hyperparams/ppo.yml

==================  ==========================================================================
key                 meaning (as the zoo reads it)
==================  ==========================================================================
``env_wrapper``     ``baselines.training.wrappers.FeatureWrapper`` with its keywords ``action`` (the
                    :class:`~baselines.inference.actions.ActionMap`) and ``features`` (the
                    :class:`~baselines.inference.features.FeatureSet`): what the agent sees and commands
``callback``        ``baselines.training.callbacks.SelectBest`` with ``every``, ``episodes``, ``metric``,
                    ``condition`` and ``limits`` (:class:`Selection`): early stopping on
                    validation episodes; ``baselines.training.callbacks.StopAt`` with ``timesteps``:
                    the run ends there, the schedules still spanning ``n_timesteps``
``normalize``       ``VecNormalize``'s keywords, e.g. ``{norm_obs: false, norm_reward: true}``
                    (the algorithm's ``gamma`` is added), ``true`` for both, or absent
``policy_kwargs``   a mapping, or the zoo's string ``"dict(activation_fn=nn.Tanh, ...)"``, which
                    ``flexjoint train`` parses without ``eval`` (literals and ``nn.<name>`` only)
``noise_type``      ``normal`` or ``ornstein-uhlenbeck``, with ``noise_std`` (off-policy only)
``learning_rate``,  a number, or ``lin_<value>``: linear from the value to 0 over training
``clip_range``
``n_timesteps``     write ``!!float 2.4e6``: YAML reads a bare ``2.4e6`` as text
==================  ==========================================================================

``flexjoint train`` keeps its own fast path: with this package's ``FeatureWrapper`` it builds
the batched pipeline of :func:`baselines.training.vec_env.make_training_env` instead of the zoo's
``DummyVecEnv`` of wrapped single envs; both run the same feature and action functions.

Two keys are ``flexjoint train``'s own, which the zoo does not read (a block with either is not
for ``rl_zoo3.train``): ``trainer`` (``sb3``, the default, or ``skrl``, :class:`Trainer`) and
``backend`` (``numpy``, the default, or ``torch``: the batched training env's
:class:`~flexjoint_gym.vector_env.Backend`; ``flexjoint train --backend torch`` adds it to the run's
block).
This module needs no torch: it only reads and checks the blocks.
"""

from __future__ import annotations

import ast
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.benchmark.conditions import CONDITIONS
from baselines.inference.actions import ActionMap
from baselines.inference.features import FeatureSet
from flexjoint_gym import ENV_ID
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.vector_env import Backend

__all__ = [
    "FEATURE_WRAPPER",
    "HYPERPARAMS_DIR",
    "SELECT_BEST",
    "SELECT_METRICS",
    "STOP_AT",
    "HyperParams",
    "Trainer",
    "RunError",
    "Selection",
    "current_name",
    "load_hyperparams",
    "parse_kwargs_string",
]

HYPERPARAMS_DIR = Path(__file__).resolve().parents[1] / "hyperparams"
FEATURE_WRAPPER = "baselines.training.wrappers.FeatureWrapper"
SELECT_BEST = "baselines.training.callbacks.SelectBest"
STOP_AT = "baselines.training.callbacks.StopAt"
#: the modules of this package's wrappers, callbacks and policies as the recipes and manifests
#: written before ``baselines.rl`` became ``baselines.inference`` and ``baselines.training`` name them
FORMER_MODULES = {
    "baselines.rl.wrappers.": "baselines.training.wrappers.",
    "baselines.rl.callbacks.": "baselines.training.callbacks.",
    "baselines.rl.policies.": "baselines.training.policies.",
}
#: the metrics ``SelectBest`` can minimize (medians over the validation episodes that did not fail)
SELECT_METRICS = ("e1_rmse", "e1_rmse_after", "e1_rmse_geomean", "steady_amplitude", "torque_rms", "torque_tv_rate")
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
#: zoo keys that ``flexjoint train`` does not carry out
UNSUPPORTED = ("frame_stack", "vec_env_wrapper", "monitor_kwargs", "replay_buffer_class", "replay_buffer_kwargs")
SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")


class RunError(RuntimeError):
    """A training request that cannot be carried out (bad input, or a run in the way)."""


class Trainer(ChoiceEnum):
    """What trains a block (its ``trainer`` key): stable-baselines3 (the default, and rl-zoo3's
    files), or skrl's PPO (:mod:`baselines.training.skrl_trainer`, the ``torch-rl`` extra)."""

    SB3 = "sb3"
    SKRL = "skrl"


def current_name(dotted: str) -> str:
    """A dotted name of a block, with a former module of this package (:data:`FORMER_MODULES`) replaced."""
    for former, current in FORMER_MODULES.items():
        if dotted.startswith(former):
            return current + dotted[len(former) :]
    return dotted


def load_hyperparams(algo: Any, path: Path | None = None, env_id: str = ENV_ID) -> dict[str, Any]:
    """The hyperparameter block of ``env_id`` in ``path`` (default ``<algo>.yml``), as a plain copy."""
    import yaml

    path = Path(path or HYPERPARAMS_DIR / f"{getattr(algo, 'value', algo)}.yml")
    if not path.is_file():
        raise RunError(f"--hyperparams: no such file {path}")
    blocks = yaml.safe_load(path.read_text())
    if not isinstance(blocks, dict):
        raise RunError(f"{path} must map env ids to hyperparameter blocks, got {type(blocks).__name__}")
    if env_id not in blocks:
        raise RunError(f"{path} has no block for {env_id}; blocks: {sorted(blocks)}")
    return json.loads(json.dumps(blocks[env_id]))


@dataclass(frozen=True)
class Selection:
    """``SelectBest``'s keywords: evaluate every ``every`` steps on ``episodes`` validation
    episodes and keep the checkpoint with the fewest failed episodes, then the lowest median ``metric``.
    ``condition`` names the benchmark condition of those episodes
    (:data:`baselines.benchmark.conditions.CONDITIONS`, e.g. ``mismatch-40%`` for a robust
    recipe), or a list of conditions: the same episodes run in each, the failures are summed and
    the score is the geometric mean of the conditions' medians (each condition counts by its
    relative change, whatever its scale); without one they are the training env's nominal scenario.
    ``limits`` bounds other metrics by a ratio to the tuned SMC's median on the same episodes,
    e.g. ``{torque_tv_rate: 3.0}``: among checkpoints with as few failures, one within every bound
    (in every condition) ranks before any outside, whatever its ``metric``."""

    every: int
    episodes: int = 10
    metric: str = "e1_rmse_after"
    condition: str | tuple[str, ...] | None = None
    limits: dict[str, float] | None = None

    def __post_init__(self):
        for name in ("every", "episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise RunError(f"SelectBest.{name} must be a positive integer, got {value!r}")
        if self.metric not in SELECT_METRICS:
            raise RunError(f"SelectBest.metric must be one of {SELECT_METRICS}, got {self.metric!r}")
        if self.condition is not None:
            names = [self.condition] if isinstance(self.condition, str) else self.condition
            if not isinstance(names, (list, tuple)) or not names:
                raise RunError(
                    f"SelectBest.condition must be a condition name or a non-empty list of them, got {self.condition!r}"
                )
            for name in names:
                if name not in CONDITIONS:
                    raise RunError(f"SelectBest.condition must be one of {list(CONDITIONS)}, got {name!r}")
            if len(set(names)) != len(names):
                raise RunError(f"SelectBest.condition names a condition twice: {list(names)}")
            if not isinstance(self.condition, str):
                object.__setattr__(self, "condition", tuple(names))
        if self.limits is not None:
            if not isinstance(self.limits, dict) or not self.limits:
                raise RunError(
                    f"SelectBest.limits must map metrics to ratios to the tuned SMC, e.g. {{torque_tv_rate: 3.0}}, "
                    f"got {self.limits!r}"
                )
            for key, ratio in self.limits.items():
                if key not in SELECT_METRICS:
                    raise RunError(f"SelectBest.limits: each metric must be one of {SELECT_METRICS}, got {key!r}")
                if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not 0 < ratio < math.inf:
                    raise RunError(
                        f"SelectBest.limits.{key} must be a positive, finite ratio to the tuned SMC's median, "
                        f"got {ratio!r}"
                    )
            object.__setattr__(self, "limits", {key: float(ratio) for key, ratio in self.limits.items()})

    @classmethod
    def from_config(cls, raw: Any) -> Selection:
        if not isinstance(raw, dict):
            raise RunError(
                f"SelectBest's keywords must be a mapping (every, episodes, metric, condition, limits), got {raw!r}"
            )
        try:
            return cls(**raw)
        except TypeError as err:
            raise RunError(f"SelectBest: {err}") from None


def _entries(key: str, value: Any) -> list[tuple[str, dict[str, Any]]]:
    """The zoo's ``env_wrapper``/``callback`` value (a name, ``{name: kwargs}``, or a list of those)."""
    out = []
    for item in value if isinstance(value, list) else [value]:
        if isinstance(item, str):
            out.append((current_name(item), {}))
        elif isinstance(item, dict) and len(item) == 1 and isinstance(next(iter(item.values())) or {}, dict):
            name, kwargs = next(iter(item.items()))
            out.append((current_name(name), dict(kwargs or {})))
        else:
            raise RunError(f"{key}: each entry must be a dotted name or {{name: {{keywords}}}}, got {item!r}")
    return out


def parse_kwargs_string(text: str, names: dict[str, Any] | None = None) -> dict[str, Any]:
    """The zoo's ``"dict(key=value, ...)"`` without ``eval``: literal values, nested ``dict(...)``,
    and ``nn.<name>`` looked up in ``names`` (e.g. ``{"nn": torch.nn}``; kept as text if None)."""
    try:
        node = ast.parse(text, mode="eval").body
    except SyntaxError:
        node = None
    if not _is_dict_call(node):
        raise RunError(f"expected 'dict(key=value, ...)', got {text!r}")
    return _dict_call(node, names, text)


def _is_dict_call(node: Any) -> bool:
    return isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args


def _dict_call(node: ast.Call, names: dict[str, Any] | None, text: str) -> dict[str, Any]:
    out = {}
    for kw in node.keywords:
        value = kw.value
        if _is_dict_call(value):
            out[kw.arg] = _dict_call(value, names, text)
        elif isinstance(value, ast.Attribute) and isinstance(value.value, ast.Name) and value.value.id == "nn":
            out[kw.arg] = value.attr if names is None else _named(names, value.attr, text)
        else:
            try:
                out[kw.arg] = ast.literal_eval(value)
            except ValueError:
                raise RunError(f"only literals, dict(...) and nn.<name> are understood in {text!r}") from None
    return out


def _named(names: dict[str, Any], attr: str, text: str) -> Any:
    if not hasattr(names["nn"], attr):
        raise RunError(f"torch.nn has no {attr!r} (in {text!r})")
    return getattr(names["nn"], attr)


def _check_schedule(key: str, value: Any) -> None:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return
    prefix, _, number = str(value).partition("_")
    try:
        start = float(number)
    except ValueError:
        start = math.nan
    if not isinstance(value, str) or prefix != "lin" or not (math.isfinite(start) and start > 0):
        raise RunError(f"{key} must be a number or 'lin_<positive number>' (rl-zoo3's schedule), got {value!r}")


@dataclass(frozen=True)
class HyperParams:
    """One parsed block. ``model`` holds the algorithm's own keywords, as written."""

    raw: dict[str, Any]
    n_envs: int
    n_timesteps: int
    policy: str
    env_kwargs: dict[str, Any]
    normalize: dict[str, Any] | None
    action_map: ActionMap
    feature_set: FeatureSet
    selection: Selection | None
    callbacks: tuple[tuple[str, dict[str, Any]], ...]
    noise: tuple[str, float] | None
    model: dict[str, Any]
    stop_at: int | None = None  # StopAt's timesteps, if the block has it: the run ends there
    trainer: Trainer = Trainer.SB3  # the block's trainer key (absent: stable-baselines3)
    backend: Backend = Backend.NUMPY  # the block's backend key: the training env's (absent: numpy)

    @classmethod
    def parse(cls, raw: dict[str, Any]) -> HyperParams:
        """Check a block and split it; a bad key raises :class:`RunError` naming it."""
        if not isinstance(raw, dict):
            raise RunError(f"a hyperparameter block must be a mapping, got {raw!r}")
        rest = json.loads(json.dumps(raw))
        try:
            trainer = Trainer.coerce(rest.pop("trainer", Trainer.SB3.value), "HyperParams", "trainer")
            backend = Backend.coerce(rest.pop("backend", Backend.NUMPY.value), "HyperParams", "backend")
        except ValueError as err:
            raise RunError(str(err)) from None
        bad = [k for k in UNSUPPORTED if k in rest]
        if bad:
            raise RunError(f"flexjoint train does not support {bad}; train such blocks with rl_zoo3")
        action_map, feature_set = _wrapper(rest.pop("env_wrapper", None))
        selection, stop_at, callbacks = _callbacks(rest.pop("callback", None))
        n_timesteps = int(float(rest.pop("n_timesteps", 100_000)))
        if stop_at is not None and stop_at >= n_timesteps:
            raise RunError(f"StopAt.timesteps must be below n_timesteps ({n_timesteps}), got {stop_at}")
        for key in SCHEDULED:
            if key in rest:
                _check_schedule(key, rest[key])
        if isinstance(rest.get("policy_kwargs"), str):
            parse_kwargs_string(rest["policy_kwargs"])
        return cls(
            raw=json.loads(json.dumps(raw)),
            n_envs=int(rest.pop("n_envs", 1)),
            n_timesteps=n_timesteps,
            policy=rest.pop("policy", "MlpPolicy"),
            env_kwargs=rest.pop("env_kwargs", {}) or {},
            normalize=_normalize(rest.pop("normalize", False), rest.get("gamma")),
            action_map=action_map,
            feature_set=feature_set,
            selection=selection,
            callbacks=callbacks,
            noise=_noise(rest.pop("noise_type", None), rest.pop("noise_std", None)),
            model=rest,
            stop_at=stop_at,
            trainer=trainer,
            backend=backend,
        )


def _wrapper(value: Any) -> tuple[ActionMap, FeatureSet]:
    if value is None:
        raise RunError(f"flexjoint train trains on the features: the block needs env_wrapper: {FEATURE_WRAPPER}")
    entries = _entries("env_wrapper", value)
    names = [name for name, _ in entries]
    if names != [FEATURE_WRAPPER]:
        raise RunError(f"flexjoint train supports env_wrapper {FEATURE_WRAPPER}, got {names}")
    kwargs = entries[0][1]
    unknown = sorted(set(kwargs) - {"action", "features"})
    if unknown:
        raise RunError(f"FeatureWrapper takes the keywords action and features in a file, got {unknown}")
    action_map = ActionMap.from_config(kwargs.get("action"))
    feature_set = FeatureSet.from_config(kwargs.get("features"))
    feature_set.check(action_map)
    return action_map, feature_set


def _callbacks(value: Any) -> tuple[Selection | None, int | None, tuple]:
    """The block's ``SelectBest`` (as a :class:`Selection`), ``StopAt``'s timesteps and the other callbacks."""
    if value is None:
        return None, None, ()
    selection, stop_at, others = None, None, []
    for name, kwargs in _entries("callback", value):
        if name == SELECT_BEST:
            selection = Selection.from_config(kwargs)
        elif name == STOP_AT:
            stop_at = _stop_at(kwargs)
        else:
            others.append((name, kwargs))
    return selection, stop_at, tuple(others)


def _stop_at(kwargs: dict[str, Any]) -> int:
    value = kwargs.get("timesteps")
    if set(kwargs) != {"timesteps"} or isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise RunError(
            f"StopAt takes one keyword, timesteps, a positive integer, e.g. {{timesteps: 1275000}}; got {kwargs!r}"
        )
    return value


def _normalize(value: Any, gamma: Any) -> dict[str, Any] | None:
    if value is False or value is None:
        return None
    if value is True:
        kwargs = {}
    elif isinstance(value, dict):
        kwargs = dict(value)
    elif isinstance(value, str):
        kwargs = parse_kwargs_string(value)
    else:
        raise RunError(f"normalize must be true, false, VecNormalize's keywords or 'dict(...)', got {value!r}")
    if gamma is not None:  # as the zoo does: the algorithm's discount
        kwargs["gamma"] = gamma
    return kwargs


def _noise(kind: Any, std: Any) -> tuple[str, float] | None:
    if kind is None:
        if std is not None:
            raise RunError("noise_std needs a noise_type (normal or ornstein-uhlenbeck), as in rl-zoo3")
        return None
    if kind not in NOISE_TYPES or std is None:
        raise RunError(f"noise_type must be one of {NOISE_TYPES}, with a noise_std; got {kind!r}, {std!r}")
    return kind, float(std)

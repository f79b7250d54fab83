"""The torch backend of the vector env: N copies stepped as tensors on a device, compiled.

``gym.make_vec("FlexibleJoint-v0", num_envs=N, vectorization_mode="vector_entry_point",
backend="torch", device="cpu", dtype="float64")`` (or ``FlexibleJointVectorEnv(N, scenario,
backend="torch", ...)``) builds a :class:`FlexibleJointTorchVectorEnv`. It runs the same
physics as the numpy vector env: :func:`flexjoint_gym.dynamics.integrate` and
:func:`flexjoint_gym.reward.reward`, which are written against the array API and run on torch
tensors unchanged, with the disturbance, the reference, the observation noise, the termination
rule and the autoreset evaluated batched on the device. One step is one kernel,
:func:`step_kernel`, which ``torch.export`` and AOTInductor build once per scenario for every
``num_envs`` (a dynamic dimension) and keep on disk (:func:`compiled`), so that later processes
load it instead of building it.

The random numbers are those of the numpy env: each copy has the same generators, seeded as the
numpy env seeds them, and its episodes are drawn in numpy (:func:`core.draw_episodes`) in the same
order, one episode ahead: the next episode's start waits on the device, so that the kernel itself
restarts a copy whose episode ended (on the next step under Gymnasium's ``NEXT_STEP`` autoreset, the
default; within the step that ends it under ``SAME_STEP``, what SB3 and skrl step), and the host then
writes that episode's parameters and draws the following ones (under ``NEXT_STEP`` for many copies in
one call). Copy i of a seed is
therefore the same episode in both backends; in
float64 they agree to rounding (``torch.sin`` and ``numpy.sin`` may differ in the last bit), which
``tests/test_torch_vector_env.py`` bounds at 1e-9 over whole episodes.

Two interfaces:

- numpy arrays in and out (the default), with the numpy env's ``info`` keys and masks, so that
  SB3, ``flexjoint compare`` and Gymnasium's wrappers take it unchanged;
- tensors in and out (``tensors=True``): observations, rewards, terminations, truncations and
  ``info`` stay tensors on ``device``, for torch-native trainers.
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from flexjoint_gym import core
from flexjoint_gym import disturbances as dist
from flexjoint_gym import references as refs
from flexjoint_gym.dynamics import integrate
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.params import PlantCoefficients
from flexjoint_gym.reward import reward
from flexjoint_gym.validation import check_choice
from flexjoint_gym.vector_env import (
    _BYTES_PER_COPY,
    _REASONS,
    MAX_BATCH_BYTES,
    FlexibleJointVectorEnv,
    _final_observations,
    _masked,
    _read_only,
)

__all__ = [
    "CompileFallbackWarning",
    "DType",
    "bare_kernel",
    "compiled",
    "kernel_cache_dir",
    "FlexibleJointTorchVectorEnv",
    "compile_status",
    "step_kernel",
]


class DType(ChoiceEnum):
    """The float dtype of the torch backend's state and arithmetic."""

    FLOAT64 = "float64"
    FLOAT32 = "float32"


_TORCH_DTYPES = {DType.FLOAT64: torch.float64, DType.FLOAT32: torch.float32}


# -- the batched signals on the device ------------------------------------------------------------
def _signal_kinds(disturbance) -> tuple:
    """The disturbance as a static tuple of ``(kind, n_params)`` components, or None if one is not known."""
    kinds = []
    for c in disturbance.components if isinstance(disturbance, dist.SumDisturbance) else (disturbance,):
        kind = {
            dist.ZeroDisturbance: "zero",
            dist.SineDisturbance: "sine",
            dist.RandomDisturbance: "random",
            dist.StepDisturbance: "step",
        }.get(type(c))
        if kind is None:
            return None
        kinds.append((kind, c.n_params))
    return (isinstance(disturbance, dist.SumDisturbance), tuple(kinds))


def _random_components(disturbance) -> list[tuple[int, np.ndarray]]:
    """``(offset in theta, angular frequencies)`` of each random multi-sine component, in order."""
    out, start = [], 0
    for c in disturbance.components if isinstance(disturbance, dist.SumDisturbance) else (disturbance,):
        if isinstance(c, dist.RandomDisturbance):
            out.append((start, dist.ms.TWO_PI * c.frequencies))
        start += c.n_params
    return out


def _disturbance_at(kinds: tuple, basis: torch.Tensor, theta: torch.Tensor, j: list, h2: float) -> list:
    """d at the stages of this step, a list of S ``(N,)`` rows, from each copy's ``theta`` (``(P, N)``).

    ``j`` (S ``(N,)`` int64 rows) are the copies' own grid indices (times ``j · h2``). A random multi-sine
    is evaluated on the shared clock instead: ``basis`` holds ``(sin ω_i T_s, cos ω_i T_s)`` of its
    components at the stage times ``T_s`` of the batch's clock (``(2n, S)``, the same for every
    copy), and its theta was rotated at the copy's reset by the phase of the clock then
    (:meth:`FlexibleJointTorchVectorEnv._rotated`), so that ``Σ θ'_i basis_i`` is the copy's own
    ``Σ θ_i b_i(t)``: one product per term, without a per-copy lookup. The terms are summed left to
    right and a sum of components is added to 0, in the order of :meth:`Disturbance.grid`. Each
    stage is its own row (not one ``(S, N)`` array), so that the compiled step reads theta once.
    """
    return [_disturbance_stage(kinds, basis[:, s], theta, js, h2) for s, js in enumerate(j)]


def _disturbance_stage(kinds: tuple, basis: torch.Tensor, theta: torch.Tensor, j: torch.Tensor, h2: float):
    """:func:`_disturbance_at` at one stage: ``basis`` ``(2n,)``, ``j`` ``(N,)``."""
    is_sum, components = kinds
    total = None
    start, row = 0, 0
    for kind, n in components:
        th = theta[start : start + n]
        start += n
        if kind == "zero":
            value = torch.zeros(j.shape, dtype=theta.dtype, device=theta.device)
        elif kind == "sine":
            t = j.to(theta.dtype) * h2
            value = th[0] * torch.sin(th[1] * t + th[2])
        elif kind == "step":
            t = j.to(theta.dtype) * h2
            value = torch.where(t >= th[1], th[0], torch.zeros_like(t))
        else:  # random
            rows = basis[row : row + n]
            row += n
            value = rows[0] * th[0]
            for i in range(1, n):
                value = value + rows[i] * th[i]
        if not is_sum:
            return value
        total = (torch.zeros(j.shape, dtype=theta.dtype, device=theta.device) if total is None else total) + value
    return total


def _reference_kind(reference) -> str | None:
    if type(reference) in (refs.Sine, refs.RandomSine):
        return "sine"
    return {refs.Constant: "constant", refs.SmoothStep: "smooth-step", refs.RandomMultiSine: "multi-sine"}.get(
        type(reference)
    )


def _reference_at(kind: str, n_components: int, prepared: torch.Tensor, t: torch.Tensor) -> tuple:
    """The reference rows of :meth:`Reference.evaluate_prepared` at the times ``t`` (``(N,)``).

    ``prepared`` holds a column per copy (``(R, N)``); the result is the tuple of the five
    ``(N,)`` rows xd, xd', xd'', xd''', xd''''.
    """
    if kind == "sine":  # multisine.sine_rows
        arg = prepared[0] * t + prepared[1]
        sin, cos = torch.sin(arg), torch.cos(arg)
        return tuple(prepared[2 + k] * (cos if k % 2 else sin) for k in range(5))
    if kind == "constant":
        return (prepared[0] + torch.zeros_like(t), *(torch.zeros_like(t) for _ in range(4)))
    if kind == "smooth-step":  # references.SmoothStep.evaluate
        x0, x1, start, duration = prepared[0], prepared[1], prepared[2], prepared[3]
        u = torch.clamp((t - start) / duration, 0.0, 1.0)
        v = 1.0 - u
        uv = u * v
        s = u**5 * (126.0 + u * (-420.0 + u * (540.0 + u * (-315.0 + 70.0 * u))))
        step = x1 - x0
        g1 = step / duration
        g2 = g1 / duration
        g3 = g2 / duration
        g4 = g3 / duration
        return (
            torch.where(s < 0.5, x0 + step * s, x1 - step * (1.0 - s)),
            g1 * 630.0 * uv**4,
            g2 * 2520.0 * uv**3 * (v - u),
            g3 * 2520.0 * uv**2 * (3.0 - 14.0 * uv),
            g4 * 15120.0 * uv * (v - u) * (1.0 - 7.0 * uv),
        )
    # multi-sine: multisine.derivatives
    n = n_components
    amp, omega = prepared[:n], dist.ms.TWO_PI * prepared[n : 2 * n]
    arg = omega * t + prepared[2 * n : 3 * n]
    sin, cos = torch.sin(arg), torch.cos(arg)
    rows, scale = [], amp
    for k in range(5):
        term = (scale * (sin if k % 2 == 0 else cos)).sum(dim=0)
        rows.append(term if k % 4 in (0, 1) else -term)
        scale = scale * omega
    return tuple(rows)


def _minimum(x: torch.Tensor, c: float) -> torch.Tensor:
    return torch.clamp(x, max=c)


def _observation_rows(xs: tuple, ref: tuple, noise: tuple | None, high: tuple) -> list:
    """The nine float32 rows of the observations (``(9, N)`` as the numpy env fills them): state and
    reference, the noise added in float32 and the result clipped to the Box (``high``, floats)."""
    rows = [v.to(torch.float32) for v in (*xs, *ref)]
    if noise is None:
        return rows
    rows[:4] = [r + n for r, n in zip(rows[:4], noise, strict=True)]
    return [torch.clamp(r, -h, h) for r, h in zip(rows, high, strict=True)]


# -- the step kernel ----------------------------------------------------------------------------
#: Rows of the ``pending`` table: where each copy's next episode starts (x0, the reference rows at
#: t = 0, d(0) and the observation noise of step 0), written when that episode is drawn.
_PENDING_ROWS = 14


def step_kernel(
    x: torch.Tensor,
    k: torch.Tensor,
    a: torch.Tensor,
    a_prev: torch.Tensor,
    d_now: torch.Tensor,
    table: torch.Tensor,
    basis: torch.Tensor,
    restart: torch.Tensor,
    pending: torch.Tensor,
    noise: torch.Tensor | None,
    coeffs: tuple | None,
    plan: tuple,
) -> tuple:
    """One whole step of every copy, autoreset included: what the numpy env's ``step`` computes.

    The disturbance at the stages, :func:`dynamics.integrate`, the reference, :func:`reward.reward`,
    :func:`core.within_limits`, the observation (noise, clip of terminal observations) and, for the
    copies that restart, the first observation of their next episode, read from ``pending``. Under
    ``NEXT_STEP`` autoreset these are the copies in ``restart`` (their episode ended on the previous
    step): their reward is 0, they neither terminate nor truncate, their action is ignored. Under
    ``SAME_STEP`` (the plan's last entry) they are the copies whose episode ends on this step:
    they keep their reward and end masks, and their final observation, state, reference,
    disturbance and time are returned beside the next episode's.

    Args:
        x: the states, ``(4, N)`` (a row per component); ``k``: the steps done, ``(N,)`` int64.
        a: the actions ``(N,)`` (clipped here); ``a_prev``: the previous ones; ``d_now``: d at the step's start.
        table: each copy's episode as columns ``(Q, N)``: the disturbance's theta (random multi-sines
            rotated onto the batch's clock, :meth:`FlexibleJointTorchVectorEnv._rotated`), the prepared
            reference, and the six plant coefficients when the plant is randomized.
        basis: ``(2n, S)``, the random multi-sines' ``(sin, cos)`` at this step's stage times.
        pending: ``(14, N)``: x0, the reference rows at 0, d(0) and step 0's noise of each next episode.
        noise: ``(N, n_steps + 1, 4)`` float32 observation noise, or None.
        coeffs: the plant's coefficients as floats, or None when they are rows of ``table``.
        plan: the static constants (hashable; the compiled kernel is specialized on them), see
            :meth:`FlexibleJointTorchVectorEnv._plan`.

    Returns:
        ``(x, k, a_prev, d_now, ref, obs, r, terminated, truncated, torque, time)``: the next step's
        inputs (``a_prev`` the action applied, 0 where a copy restarted), the reference rows ``(5, N)``,
        the float32 observations' rows ``(9, N)``, the rewards, the two end masks, the torque applied (0
        where a copy restarted) and the copies' times; under ``SAME_STEP`` followed by the step's own
        ``(obs, x, ref, d, time, torque)`` before the restarts (the final ones of the copies that ended).
    """
    dt, substeps, h2, n_steps, max_torque, angle_limit, velocity_limit, weights, lower, damped = plan[:10]
    kinds, rk, rn, nt, nr, high, same_step = plan[10:]
    stride = 2 * substeps
    a = torch.clamp(a, -1.0, 1.0)
    u = max_torque * a
    theta, prepared = table[:nt], table[nt : nt + nr]
    if coeffs is None:
        coeffs = PlantCoefficients(*table[nt + nr : nt + nr + 6].unbind(0))
    kc = torch.clamp(k, max=n_steps - 1)
    d_new = _disturbance_at(kinds, basis, theta, [stride * kc + s for s in range(1, stride + 1)], h2)
    x1, x2, x3, x4 = integrate(tuple(x.unbind(0)), u, [d_now, *d_new], dt, substeps, coeffs, torch.sin, damped)
    k1 = k + 1
    ref = _reference_at(rk, rn, prepared, (stride * k1).to(x.dtype) * h2)
    r = reward(x1 - ref[0], x2 - ref[1], a, a_prev, weights, _minimum)
    terminated = ~core.within_limits(x1, x2, x3, x4, angle_limit, velocity_limit)
    truncated = k1 >= n_steps
    noise_k = None
    if noise is not None:
        noise_k = noise[torch.arange(noise.shape[0], device=noise.device), torch.clamp(k1, max=n_steps)].unbind(1)
    obs = _observation_rows((x1, x2, x3, x4), ref, noise_k, high)
    # A runaway state may be beyond float32: terminal observations are cleaned and clipped.
    clean = [torch.clamp(torch.nan_to_num(o, nan=0.0), -h, h) for o, h in zip(obs, high, strict=True)]
    obs = [torch.where(terminated, c, o) for c, o in zip(clean, obs, strict=True)]
    r = torch.where(torch.isfinite(r), r, torch.full_like(r, lower))
    # The copies that restart take their next episode's first step instead.
    x0, ref0 = pending[:4].unbind(0), pending[4:9].unbind(0)
    noise0 = tuple(row.to(torch.float32) for row in pending[10:14].unbind(0)) if noise is not None else None
    obs0 = _observation_rows(x0, ref0, noise0, high)
    zero = torch.zeros_like(a)
    if same_step:
        restart = terminated | truncated
    k_next = torch.where(restart, torch.zeros_like(k1), k1)

    def restarted(new, old):
        return torch.stack([torch.where(restart, n, o) for n, o in zip(new, old, strict=True)])

    x_next = restarted(x0, (x1, x2, x3, x4))
    a_next = torch.where(restart, zero, a)
    d_next = torch.where(restart, pending[9], d_new[-1])
    ref_next, obs_next = restarted(ref0, ref), restarted(obs0, obs)
    time_next = (stride * k_next).to(x.dtype) * h2
    if same_step:
        final = (
            torch.stack(obs),
            torch.stack((x1, x2, x3, x4)),
            torch.stack(ref),
            d_new[-1],
            (stride * k1).to(x.dtype) * h2,
            u,
        )
        torque = torch.where(restart, zero, u)
        return (x_next, k_next, a_next, d_next, ref_next, obs_next, r, terminated, truncated, torque, time_next, *final)
    stepped = ~restart
    return (
        x_next,
        k_next,
        a_next,
        d_next,
        ref_next,
        obs_next,
        torch.where(restart, zero, r),
        terminated & stepped,
        truncated & stepped,
        torch.where(restart, zero, u),
        time_next,
    )


# -- compilation ----------------------------------------------------------------------------------
#: What the process has done with the step kernel: whether it runs compiled, why not, and what its
#: first use cost (``build_s`` when it was built here, ``load_s`` when it came from the disk cache).
_STATUS: dict[str, Any] = {"compiled": None, "reason": None, "build_s": None, "load_s": None}
_WARNED: set[str] = set()
_RUNNERS: dict[str, Any] = {}

#: The modules, and this module's functions, that the compiled kernels are made of: a change to any of
#: them is a new kernel (a change to the env's bookkeeping around the kernel is not).
_SOURCES = ("flexjoint_gym.dynamics", "flexjoint_gym.reward", "flexjoint_gym.core")
_KERNEL_FUNCTIONS = (
    "_disturbance_at",
    "_disturbance_stage",
    "_reference_at",
    "_minimum",
    "_observation_rows",
    "step_kernel",
    "_StepModule",
)

#: Inductor's options for the kernels: no runtime checks of indirect indices (the kernel's indices
#: are clamped), and the C++ wrapper (a thin launcher) built without optimization, which halves a build.
_INDUCTOR_CONFIGS = {"assert_indirect_indexing": False, "aot_inductor.compile_wrapper_opt_level": "O0"}


def compile_status() -> dict[str, Any]:
    """Whether the step kernel runs compiled in this process, why not if it does not, and its build or load time [s]."""
    return dict(_STATUS)


def kernel_cache_dir() -> Path:
    """Where compiled kernels are kept: ``$FLEXJOINT_KERNEL_CACHE``, else ``$XDG_CACHE_HOME/flexjoint-gym/kernels``."""
    root = os.environ.get("FLEXJOINT_KERNEL_CACHE")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "flexjoint-gym" / "kernels"


class CompileFallbackWarning(UserWarning):
    """``torch.compile`` cannot build the step kernel here; the env steps with eager torch."""


def _fallback(reason: str) -> None:
    """Run the kernel eagerly from now on, with one warning that names why."""
    _STATUS.update(compiled=False, reason=reason)
    if reason not in _WARNED:
        _WARNED.add(reason)
        warnings.warn(
            f"FlexibleJointTorchVectorEnv: torch.compile cannot build the step kernel ({reason}); "
            "stepping with eager torch instead (correct, several times slower)",
            CompileFallbackWarning,
            stacklevel=4,
        )


def _no_compiler_reason() -> str | None:
    """Why inductor could not build C++ on this machine, or None if it can try."""
    if os.environ.get("FLEXJOINT_TORCH_COMPILE", "1") == "0":
        return "FLEXJOINT_TORCH_COMPILE=0"
    try:
        from torch._inductor import cpp_builder

        cpp_builder.get_cpp_compiler()
    except Exception as err:  # no C++ compiler, an unsupported platform
        return f"no C++ compiler: {type(err).__name__}: {err}"
    return None


_DIGEST: list[str] = []


def _source_digest() -> str:
    """torch's version and the source of the physics (computed once per process)."""
    if not _DIGEST:
        import importlib
        import inspect

        h = hashlib.sha256(torch.__version__.encode())
        for name in _SOURCES:
            h.update(inspect.getsource(importlib.import_module(name)).encode())
        for name in (*_KERNEL_FUNCTIONS, "_PeriodModule"):
            h.update(inspect.getsource(globals()[name]).encode())
        _DIGEST.append(h.hexdigest())
    return _DIGEST[0]


def kernel_path(key: str) -> Path:
    """The file of the kernel ``key`` in :func:`kernel_cache_dir`: the key, the CPU's vector extensions, torch's
    version and the physics' source, hashed (the library is built for this CPU's vector extensions)."""
    machine = f"{platform.machine()} {torch.backends.cpu.get_cpu_capability()}"
    digest = hashlib.sha256((key + machine + _source_digest()).encode()).hexdigest()[:32]
    return kernel_cache_dir() / f"{digest}.pt2"


def compiled(module: torch.nn.Module, args: tuple, dynamic: tuple, key: str):
    """``module`` built by AOTInductor for ``args``' shapes with the dimensions in ``dynamic`` free, cached on disk.

    ``torch.export`` traces the module once and AOTInductor compiles it to a shared library packaged in
    :func:`kernel_path` of ``key``; a later process loads the package instead of building it (no
    compiler involved). ``dynamic[i]`` is the dimension of ``args[i]`` that is the batch size (None:
    static), so one build serves every ``num_envs`` >= 2. Returns a function of the tensors of ``args``
    that returns the list of the module's outputs.
    """
    path = kernel_path(key)
    if path in _RUNNERS:
        return _RUNNERS[path]
    t0 = time.perf_counter()
    if not path.exists():
        reason = _no_compiler_reason() if args[0].device.type == "cpu" else None
        if reason is not None:
            raise _NoCompiler(reason)
        batch = torch.export.Dim("num_envs", min=2)
        shapes = tuple(None if d is None else {d: batch} for d in dynamic)
        program = torch.export.export(module, args, dynamic_shapes=shapes)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.partial.pt2")
        torch._inductor.aoti_compile_and_package(program, package_path=str(partial), inductor_configs=_INDUCTOR_CONFIGS)
        os.replace(partial, path)
        _STATUS["build_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
    # The package's own C++ loader: a warm start imports neither torch.export nor inductor (seconds).
    loader = torch._C._aoti.AOTIModelPackageLoader(str(path), "model", False, 1, -1)
    _STATUS["load_s"] = time.perf_counter() - t0
    _RUNNERS[path] = runner = lambda *tensors: loader.run(list(tensors))  # noqa: E731
    return runner


class _NoCompiler(RuntimeError):
    """No kernel on disk and no C++ compiler to build one."""


class _StepModule(torch.nn.Module):
    """:func:`step_kernel` with its constants inside and only tensors as arguments (what ``torch.export`` takes)."""

    def __init__(self, coeffs: tuple | None, plan: tuple, noisy: bool):
        super().__init__()
        self.coeffs, self.plan, self.noisy = coeffs, plan, noisy

    def forward(self, x, k, a, a_prev, d_now, table, basis, restart, pending, noise):
        noise = noise if self.noisy else None
        args = (x, k, a, a_prev, d_now, table, basis, restart, pending, noise)
        return step_kernel(*args, self.coeffs, self.plan)


class FlexibleJointTorchVectorEnv(FlexibleJointVectorEnv):
    """N flexible-joint arms stepped as one batch of torch tensors on ``device``.

    The arguments are those of :class:`~flexjoint_gym.vector_env.FlexibleJointVectorEnv`, with:

    Args:
        device: the torch device (``"cpu"``, ``"cuda"``, a ``torch.device``); ``"cpu"`` by default.
        dtype: ``"float64"`` (default) or ``"float32"`` (or the torch dtype): the state's and the
            arithmetic's precision. Observations are float32 in both.
        tensors: ``False`` (default): numpy arrays in and out, with the numpy env's ``info``. ``True``:
            :meth:`step` takes a tensor (or an array) of actions and returns tensors on ``device``, and
            ``info`` holds tensors (``time``, ``state`` ``(N, 4)``, ``reference``, ``disturbance``,
            ``torque``, zero for the copies that restarted) without masks or termination reasons. The
            observations, ``state`` and ``reference`` are transposed views of the kernel's rows (as the
            numpy env's arrays are); ``.contiguous()`` makes a row-major copy.
        compile: ``True`` (default) compiles the step (``torch.export`` and AOTInductor, cached on disk,
            :func:`compiled`); where it cannot build (no C++ compiler, an unsupported platform) the env
            warns once (:class:`CompileFallbackWarning`), naming why, and steps with eager torch.
            ``False`` steps eagerly without trying; so does ``num_envs = 1``.

    Observation Space:
        ``(N, 9)`` float32, as the numpy env: the state and the reference rows.

    Action Space:
        ``(N, 1)`` in [−1, 1].

    Rewards, Episode End, Arguments:
        As :class:`~flexjoint_gym.env.FlexibleJointEnv`. Autoreset is Gymnasium's ``NEXT_STEP``
        mode (the default) or ``SAME_STEP`` (``autoreset_mode``), as the numpy env's: under
        ``SAME_STEP`` the copies that end are restarted within the step, their last observation and
        info in ``info["final_obs"]`` and ``info["final_info"]`` (with ``tensors=True``: the ``(N, 9)``
        observations before the restarts, every copy's, with the mask ``info["_final_obs"]``, and the
        tensors of their info). Rendering is not supported.
    """

    def __init__(
        self,
        num_envs: int = 1,
        scenario: Any = "tracking",
        *,
        backend: str = "torch",
        device: str | torch.device | None = None,
        dtype: str | torch.dtype | None = None,
        tensors: bool = False,
        compile: bool = True,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **kwargs: Any,
    ):
        owner = "FlexibleJointTorchVectorEnv"
        check_choice(owner, "backend", backend, ("torch",))
        check_choice(owner, "render_mode", render_mode, (None,))
        check_choice(owner, "tensors", tensors, (False, True))
        check_choice(owner, "compile", compile, (False, True))
        super().__init__(num_envs, scenario, autoreset_mode=autoreset_mode, **kwargs)
        self.device = torch.device("cpu" if device is None else device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(f"{owner}.device is {str(self.device)!r}, but torch finds no CUDA device")
        if isinstance(dtype, torch.dtype):
            dtype = {v: k for k, v in _TORCH_DTYPES.items()}.get(dtype, dtype)
        self.dtype = _TORCH_DTYPES[DType.coerce(DType.FLOAT64 if dtype is None else dtype, owner, "dtype")]
        self.tensors = bool(tensors)
        self._compile = bool(compile)
        sc = self.scenario
        self._kinds = _signal_kinds(sc.disturbance)
        self._ref_kind = _reference_kind(sc.reference)
        if self._kinds is None or self._ref_kind is None:
            unknown = sc.disturbance if self._kinds is None else sc.reference
            raise ValueError(
                f"{owner}.scenario: the torch backend evaluates the built-in references and disturbances on the "
                f"device, got a {type(unknown).__name__}; use backend='numpy' for it"
            )
        if sc.has_noise:  # the noise of each copy's episode and of its next one, drawn ahead
            per_copy = _BYTES_PER_COPY + 2 * 16 * (sc.n_steps + 1)
            if self.num_envs * per_copy > MAX_BATCH_BYTES:
                raise ValueError(
                    f"{owner}.num_envs must be <= {MAX_BATCH_BYTES // per_copy} for this scenario with observation "
                    f"noise (the torch backend keeps each copy's noise for this episode and the next, {per_copy} "
                    f"bytes per copy), got {self.num_envs}"
                )
        self._random = _random_components(sc.disturbance)
        self._clock = 0  # the batch's steps so far: the clock of the random disturbances' basis
        self._n_components = getattr(sc.reference, "n_components", 0)
        self._n_theta = sc.disturbance.n_params
        self._n_ref = sc.reference.prepare(sc.reference.sample(np.random.default_rng(0))).shape[-1]
        self._runner_fn = None
        self._basis_table: tuple | None = None  # (first step, the table on the device, on the host)

    # -- helpers --------------------------------------------------------------------------------
    def _tensor(self, value, dtype=None) -> torch.Tensor:
        return torch.as_tensor(np.ascontiguousarray(value), dtype=dtype or self.dtype, device=self.device)

    def _host(self, t: torch.Tensor) -> np.ndarray:
        return t.numpy() if t.device.type == "cpu" else t.cpu().numpy()

    def _write(self, target: torch.Tensor, idx: np.ndarray, values: np.ndarray, dim: int) -> None:
        """``target``'s entries ``idx`` along ``dim`` (0 or 1) set to ``values`` (numpy, cast to target's dtype).

        On the CPU through a numpy view of the tensor's memory (a fancy-index assignment, a few µs);
        on another device by one ``index_copy_``.
        """
        if target.device.type == "cpu":
            view = target.numpy()
            if dim == 0:
                view[idx] = values
            else:
                view[:, idx] = values
            return
        at = torch.as_tensor(idx, device=target.device)
        target.index_copy_(
            dim, at, torch.as_tensor(np.ascontiguousarray(values), dtype=target.dtype, device=target.device)
        )

    def _plan(self) -> tuple:
        sc = self.scenario
        return (
            self.dt,
            int(sc.substeps),
            float(self._h2),
            int(self._n_steps),
            self.max_torque,
            float(sc.angle_limit),
            float(sc.velocity_limit),
            self._weights,
            float(sc.reward_weights.lower_bound),
            bool(self._damped),
            self._kinds,
            self._ref_kind,
            self._n_components,
            self._n_theta,
            self._n_ref,
            self._observation_high,
            self.autoreset_mode is AutoresetMode.SAME_STEP,
        )

    @property
    def _observation_high(self) -> tuple:
        return tuple(float(h) for h in self.single_observation_space.high)

    def backend_kwargs(self) -> dict[str, Any]:
        """The keywords that rebuild this backend: ``backend``, ``device``, ``dtype`` and ``compile``."""
        return {"backend": "torch", "device": self.device, "dtype": self.dtype, "compile": self._compile}

    def _constant_coeffs(self) -> tuple | None:
        return None if self._randomized else tuple(float(c) for c in self.scenario.params.coefficients())

    def _runner(self, args: tuple):
        """The compiled step kernel, or None (eager) where it cannot be built or is not asked for."""
        if self._runner_fn is not None or not self._compile or self.num_envs < 2:
            return self._runner_fn
        if _STATUS["compiled"] is False:
            return None
        if os.environ.get("FLEXJOINT_TORCH_COMPILE", "1") == "0":
            _fallback("FLEXJOINT_TORCH_COMPILE=0")
            return None
        coeffs = self._constant_coeffs()
        module = _StepModule(coeffs, self._plan(), self._noise is not None)
        dynamic = (1, 0, 0, 0, 0, 1, None, 0, 1, 0 if self._noise is not None else None)
        key = repr(("step", self._plan(), coeffs, self._noise is not None, str(self.dtype), self.device.type))
        try:
            self._runner_fn = compiled(module, args, dynamic, key)
        except _NoCompiler as err:
            _fallback(str(err))
            return None
        except Exception as err:  # inductor could not build: a compiler error, an unsupported op or platform
            first = str(err).strip().splitlines()[0] if str(err).strip() else ""
            _fallback(f"{type(err).__name__}: {first}")
            return None
        _STATUS.update(compiled=True, reason=None)
        return self._runner_fn

    def _call_kernel(self, args: tuple) -> list:
        runner = self._runner(args)
        if runner is None:
            coeffs = self._constant_coeffs()
            noise = args[-1] if self._noise is not None else None
            return step_kernel(*args[:-1], noise, coeffs, self._plan())
        return runner(*args)

    # -- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        x0 = self._option_initial_state(options)
        fresh = self._fresh_streams(seed)
        self._reseed(seed)
        sc = self.scenario
        dev, dt = self.device, self.dtype
        self._initial_state = x0
        self._clock = 0
        self._basis_table = None
        coeffs = sc.params.coefficients()
        self._damped = coeffs.damped
        width = self._n_theta + self._n_ref + (6 if self._randomized else 0)
        self._table = torch.zeros((width, n), dtype=dt, device=dev)
        noisy = sc.has_noise
        self._noise = torch.zeros((n, self._n_steps + 1, 4), dtype=torch.float32, device=dev) if noisy else None
        # The next episode of every copy, drawn ahead: on the host (its table columns, before the rotation
        # onto the clock, which depends on when it starts) and on the device (where it starts).
        if self._pending_host is None or self._pending_host.shape != (n, width):
            self._pending_host = np.zeros((n, width))
            self._pending_starts = np.zeros((n, _PENDING_ROWS))
            self._pending_drawn = [{} for _ in range(n)]
            self._empty = np.ones(n, dtype=bool)
        self._pending = torch.zeros((_PENDING_ROWS, n), dtype=dt, device=dev)
        if noisy and self._pending_noise is None:
            self._pending_noise = torch.zeros_like(self._noise)
        self._no_noise = torch.zeros(1, dtype=torch.float32, device=dev)
        # A copy that continues its streams starts the episode it drew ahead; the others draw it now.
        self._empty |= fresh
        carry = np.flatnonzero(~self._empty)
        draw = np.flatnonzero(self._empty)
        columns = np.empty((n, width))
        starts = np.empty((n, _PENDING_ROWS))
        self._drawn = [{} for _ in range(n)]
        columns[carry] = self._pending_host[carry]
        for i in carry:
            self._drawn[i] = self._pending_drawn[i]
        starts[carry] = self._pending_starts[carry]
        if noisy and carry.size:
            self._noise[torch.as_tensor(carry, device=dev)] = self._pending_noise[torch.as_tensor(carry, device=dev)]
        if draw.size:
            ep = core.draw_episodes(sc, [self._gens[i] for i in draw])
            columns[draw], starts[draw], noise = self._episode_columns(ep)
            for i, drawn in zip(draw, ep.drawn_params, strict=True):
                self._drawn[i] = drawn
            if noisy:
                self._noise[torch.as_tensor(draw, device=dev)] = torch.as_tensor(noise, device=dev)
        self._empty[:] = True
        self._refill()
        if x0 is not None:
            starts[:, :4] = x0
        self._table.copy_(self._tensor(columns.T))  # the clock is at 0: nothing to rotate
        st = self._tensor(starts.T)
        self._x = st[:4].clone()
        self._k = torch.zeros(n, dtype=torch.int64, device=dev)
        self._a_prev = torch.zeros(n, dtype=dt, device=dev)
        self._d_now = st[9].clone()
        self._ended = np.zeros(n, dtype=bool)
        ref = st[4:9]
        noise0 = tuple(row.to(torch.float32) for row in st[10:14].unbind(0)) if noisy else None
        obs = torch.stack(
            _observation_rows(tuple(self._x.unbind(0)), tuple(ref.unbind(0)), noise0, self._observation_high)
        ).T
        time_ = torch.zeros(n, dtype=dt, device=dev)
        if self.tensors:
            return obs, self._tensor_info(time_, ref, self._d_now, self._x, None)
        everyone = np.arange(n)
        info = self._numpy_info(time_, ref, self._d_now, self._x)
        info.update(self._params_info(everyone, np.ones(n, dtype=bool)))
        return self._host(obs), info

    def step(self, actions):
        if self._x is None:
            raise RuntimeError(
                "FlexibleJointTorchVectorEnv.step: the environment is closed; call reset() first"
                if self.closed
                else "call reset() before step()"
            )
        a = self._torch_actions(actions)
        restart_np = self._ended
        restart = torch.from_numpy(restart_np).to(self.device)
        args = (
            self._x,
            self._k,
            a,
            self._a_prev,
            self._d_now,
            self._table,
            self._basis(),
            restart,
            self._pending,
            self._noise if self._noise is not None else self._no_noise,
        )
        out = self._call_kernel(args)
        x, k, a_prev, d_now, ref, obs, r, terminated, truncated, torque, time_ = out[:11]
        obs = obs.T  # (N, 9), the transpose of the rows the kernel filled, as the numpy env returns it
        self._x, self._k, self._a_prev, self._d_now = x, k, a_prev, d_now
        self._clock += 1
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            return self._same_step_result(obs, r, terminated, truncated, torque, time_, ref, out[11:])
        idx = np.flatnonzero(restart_np) if restart_np.any() else None
        if idx is not None:
            self._start_pending(idx)
        terminated_np, truncated_np = self._host(terminated), self._host(truncated)
        self._ended = ended = terminated_np | truncated_np
        if self._n_empty and (self._n_empty >= self._refill_batch or (ended & self._empty).any()):
            self._refill()
        if self.tensors:
            return obs, r, terminated, truncated, self._tensor_info(time_, ref, d_now, x, torque)
        stepped = ~restart_np
        info = self._numpy_info(time_, ref, d_now, x, torque, stepped, terminated_np)
        if idx is not None:
            info.update(self._params_info(idx, restart_np))
        r_np = self._host(r)
        return (
            self._host(obs),
            r_np if r_np.dtype == np.float64 else r_np.astype(np.float64),
            terminated_np,
            truncated_np,
            info,
        )

    def _same_step_result(self, obs, r, terminated, truncated, torque, time_, ref, final) -> tuple:
        """``step``'s result under ``SAME_STEP``: the copies that ended were restarted in the kernel; their
        final observation and info go to ``info["final_obs"]`` and ``info["final_info"]``, as the numpy
        env puts them, and their next episodes are drawn at once (a copy may end again on the next step)."""
        obs_f, x_f, ref_f, d_f, time_f, torque_f = final
        terminated_np, truncated_np = self._host(terminated), self._host(truncated)
        ended = terminated_np | truncated_np
        idx = np.flatnonzero(ended)
        if idx.size:
            self._start_pending(idx)
            self._refill()
        if self.tensors:
            info = self._tensor_info(time_, ref, self._d_now, self._x, torque)
            if idx.size:
                info["final_obs"], info["_final_obs"] = obs_f.T, terminated | truncated
                info["final_info"] = self._tensor_info(time_f, ref_f, d_f, x_f, torque_f)
            return obs, r, terminated, truncated, info
        r_np = self._host(r)
        r_np = r_np if r_np.dtype == np.float64 else r_np.astype(np.float64)
        obs_np = self._host(obs)
        if not idx.size:
            info = self._numpy_info(time_, ref, self._d_now, self._x, torque, np.ones(self.num_envs, dtype=bool))
            return obs_np, r_np, terminated_np, truncated_np, info
        info = self._numpy_info(time_, ref, self._d_now, self._x, torque, ~ended)
        info.update(self._params_info(idx, ended))
        full = self._numpy_info(time_f, ref_f, d_f, x_f, torque_f, np.ones(self.num_envs, dtype=bool), terminated_np)
        info["final_obs"], info["_final_obs"] = _final_observations(self._host(obs_f).T, idx), ended.copy()
        info["final_info"], info["_final_info"] = _masked(full, ended), ended.copy()
        return obs_np, r_np, terminated_np, truncated_np, info

    def render(self):
        return None

    @property
    def state(self) -> np.ndarray:
        """The true states of the copies, an ``(N, 4)`` array of the env's dtype (a copy)."""
        if self._x is None:
            raise RuntimeError("call reset() before reading the state")
        return self._x.T.cpu().numpy().copy()

    # -- internals ------------------------------------------------------------------------------
    _pending_host: np.ndarray | None = None
    _pending_noise: torch.Tensor | None = None

    @property
    def _refill_batch(self) -> int:
        """How many copies may wait for their next episode before they are drawn together (one call)."""
        return max(16, self.num_envs // 16)

    def _fresh_streams(self, seed) -> np.ndarray:
        """The copies whose streams ``reset(seed=seed)`` starts anew (as :meth:`_reseed` decides)."""
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            return np.ones(n, dtype=bool)
        else:
            seeds = list(seed) if len(seed) == n else [0] * n  # a wrong length raises in _reseed
        return np.array([s is not None or self._gens[i] is None for i, s in enumerate(seeds)], dtype=bool)

    def _episode_columns(self, ep: core.EpisodeDraws) -> tuple:
        """The table columns ``(M, Q)`` (theta before rotation), the start rows ``(M, 14)`` and the noise of ``ep``."""
        sc = self.scenario
        m = len(ep.x0)
        prepared = sc.reference.prepare(ep.reference_theta)
        parts = [ep.disturbance_theta, prepared]
        if self._randomized:
            used = 6 if self._damped else 4  # an undamped plant's dampings stay 0
            values = np.tile(np.asarray(sc.params.coefficients(), dtype=float), (m, 1))
            values[:, :used] = [p.coefficients()[:used] for p in ep.params]
            parts.append(values)
        columns = np.concatenate([np.reshape(p, (m, -1)) for p in parts], axis=1)
        starts = np.zeros((m, _PENDING_ROWS))
        starts[:, :4] = ep.x0
        starts[:, 4:9] = np.broadcast_to(sc.reference.evaluate_prepared(prepared, np.zeros(m)), (m, 5))
        starts[:, 9] = self._grid.at(ep.disturbance_theta, np.zeros(m, dtype=np.int64))
        if ep.noise is not None:
            starts[:, 10:14] = ep.noise[:, 0]
        return columns, starts, ep.noise

    def _refill(self) -> None:
        """Draw the next episodes of the copies that have started theirs: in numpy, each from its own generators."""
        idx = np.flatnonzero(self._empty)
        self._n_empty = 0
        if not idx.size:
            return
        ep = core.draw_episodes(self.scenario, [self._gens[i] for i in idx])
        columns, starts, noise = self._episode_columns(ep)
        self._pending_host[idx] = columns
        self._pending_starts[idx] = starts  # as drawn: a later reset may drop the initial_state option
        for i, drawn in zip(idx, ep.drawn_params, strict=True):
            self._pending_drawn[i] = drawn
        if self._initial_state is not None:
            starts = starts.copy()
            starts[:, :4] = self._initial_state[idx]
        self._write(self._pending, idx, starts.T, 1)
        if noise is not None:
            self._write(self._pending_noise, idx, noise, 0)
        self._empty[idx] = False

    def _start_pending(self, idx: np.ndarray) -> None:
        """The copies ``idx`` restarted at this step (the kernel started them): their episodes' columns and noise."""
        self._write(self._table, idx, self._rotated(self._pending_host[idx]).T, 1)
        if self._noise is not None:
            at = torch.as_tensor(idx, device=self.device)
            self._noise[at] = self._pending_noise[at]
        for i in idx:
            self._drawn[i] = self._pending_drawn[i]
        self._empty[idx] = True
        self._n_empty += len(idx)

    def _torch_actions(self, actions) -> torch.Tensor:
        """The actions as ``(N,)`` of the env's dtype on the device (the kernel clips them), or ValueError."""
        n = self.num_envs
        owner = "FlexibleJointTorchVectorEnv.step"
        if isinstance(actions, torch.Tensor):
            act = actions
            if act.is_complex() or act.dtype == torch.bool:
                raise ValueError(f"{owner}: actions must be real numbers, got dtype {act.dtype}")
            if tuple(act.shape) != (n, 1):
                raise ValueError(f"{owner}: actions must have shape ({n}, 1), got shape {tuple(act.shape)}")
            a = act[:, 0].to(device=self.device, dtype=self.dtype)
            # One sum finds a NaN or an infinity (an overflow of finite values only costs the full check).
            if not bool(torch.isfinite(a.sum())) and not bool(torch.isfinite(a).all()):
                bad = torch.nonzero(~torch.isfinite(a)).flatten().cpu().numpy()
                raise ValueError(f"{owner}: actions must be finite, got non-finite ones in envs {bad}")
            return a
        arr = np.asarray(actions)
        if arr.dtype.kind not in "fiu":
            raise ValueError(
                f"{owner}: actions must be real numbers, got dtype {arr.dtype} "
                "(a complex action is not clipped into a real one)"
            )
        if arr.shape != (n, 1):
            raise ValueError(f"{owner}: actions must have shape ({n}, 1), got shape {arr.shape}")
        a = np.ascontiguousarray(arr[:, 0], dtype=np.float64 if self.dtype == torch.float64 else np.float32)
        if not math.isfinite(a.sum()) and not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"{owner}: actions must be finite, got non-finite ones in envs {bad}")
        return torch.from_numpy(a).to(self.device)

    def _rotated(self, columns: np.ndarray) -> np.ndarray:
        """``columns`` ``(M, Q)`` of episodes starting now, each random multi-sine's ``(a, b)`` on the batch's clock.

        An episode that starts at the clock's time τ reads its multi-sine at ``t = T − τ``:
        ``a sin ω(T − τ) + b cos ω(T − τ) = (a cos ωτ + b sin ωτ) sin ωT + (b cos ωτ − a sin ωτ) cos ωT``.
        """
        if not self._random:
            return columns
        theta = np.array(columns, dtype=np.float64)
        # (sin ωτ, cos ωτ) at τ = the clock now: the last stage of the step just taken, in the basis' table.
        first, _, host = self._basis_table
        at_tau = host[self._clock - 1 - first][:, -1]
        row = 0
        for start, omega in self._random:
            n = len(omega)
            sin, cos = at_tau[row : row + n], at_tau[row + n : row + 2 * n]
            row += 2 * n
            a, b = theta[:, start : start + n].copy(), theta[:, start + n : start + 2 * n].copy()
            theta[:, start : start + n] = a * cos + b * sin
            theta[:, start + n : start + 2 * n] = b * cos - a * sin
        return theta

    #: Steps of the random multi-sines' basis computed at once.
    _BASIS_CHUNK = 256

    def _basis(self) -> torch.Tensor:
        """``(sin ω_i T_s, cos ω_i T_s)`` of the random multi-sines at this step's stage times on the batch's clock.

        Tabulated on the device for :attr:`_BASIS_CHUNK` steps at a time; a step reads its ``(2n, S)`` slice.
        """
        if not self._random:
            if self._basis_table is None:
                self._basis_table = (0, torch.zeros((0, self._stride), dtype=self.dtype, device=self.device), None)
            return self._basis_table[1]
        first, table, _ = self._basis_table or (-1, None, None)
        j = self._clock - first
        if table is None or j >= len(table):
            first, j, c = self._clock, 0, self._BASIS_CHUNK
            steps = np.arange(first, first + c)[:, None]
            t = (self._stride * steps + np.arange(1, self._stride + 1)) * self._h2  # (c, S)
            rows = [dist._basis(omega, t).transpose(0, 2, 1) for _, omega in self._random]  # each (c, 2n, S)
            host = np.ascontiguousarray(np.concatenate(rows, axis=1))
            table = self._tensor(host)
            self._basis_table = (first, table, host)
        return table[j]

    def _tensor_info(self, time_, ref, d_now, x, torque) -> dict[str, torch.Tensor]:
        info = {"time": time_, "reference": ref.T, "disturbance": d_now, "state": x.T}
        if torque is not None:
            info["torque"] = torque
        return info

    def _numpy_info(self, time_, ref, d_now, x, torque=None, stepped=None, terminated=None) -> dict:
        """The numpy env's info (:meth:`FlexibleJointVectorEnv._info`) from the step's tensors (views, read-only)."""
        n = self.num_envs
        state = self._host(x).T
        info = {
            "time": self._host(time_),
            "reference": _read_only(self._host(ref).T),
            "disturbance": _read_only(self._host(d_now)),
            "state": _read_only(state),
        }
        masks = np.ones((4, n), dtype=bool)  # four separate rows, made in one allocation
        info["_time"], info["_reference"], info["_disturbance"], info["_state"] = masks
        if stepped is not None and stepped.any():
            info["torque"], info["_torque"] = self._host(torque), stepped.copy()
        if terminated is not None and terminated.any():
            reasons = np.empty(n, dtype=object)  # None everywhere
            ended = np.flatnonzero(terminated)
            finite = np.isfinite(state[ended]).all(axis=1)
            reasons[ended] = _REASONS[(~finite).astype(np.intp)]
            info["termination"], info["_termination"] = reasons, terminated.copy()
        return info


class _PeriodModule(torch.nn.Module):
    """One control period of :func:`~flexjoint_gym.dynamics.integrate` alone: held torque, d = 0 at every stage."""

    def __init__(self, coeffs: PlantCoefficients, dt: float, substeps: int):
        super().__init__()
        self.coeffs, self.dt, self.substeps = coeffs, dt, substeps

    def forward(self, x1, x2, x3, x4, u):
        d = [torch.zeros_like(u)] * (2 * self.substeps + 1)
        return integrate((x1, x2, x3, x4), u, d, self.dt, self.substeps, self.coeffs, torch.sin, False)


def bare_kernel(num_envs: int, dtype: torch.dtype, device: str = "cpu", substeps: int = 2, seed: int = 0):
    """The bare RK4 kernel, compiled as the env's step is (:func:`compiled`), and its arguments.

    The plant's arithmetic with nothing around it: ``runner(*args)`` advances ``num_envs`` states by
    one control period; its rate is the ceiling the env's step is measured against.
    """
    from flexjoint_gym.params import FlexibleJointParams

    coeffs = PlantCoefficients(*(float(c) for c in FlexibleJointParams().coefficients()))
    gen = torch.Generator().manual_seed(seed)
    x = tuple((torch.rand(num_envs, generator=gen, dtype=dtype) * 0.1).to(device) for _ in range(4))
    u = ((torch.rand(num_envs, generator=gen, dtype=dtype) - 0.5) * 40.0).to(device)
    module = _PeriodModule(coeffs, 0.01, substeps)
    if _no_compiler_reason() is not None:
        return module, (*x, u)
    key = repr(("bare-rk4", tuple(coeffs), substeps, str(dtype), torch.device(device).type))
    return compiled(module, (*x, u), (0,) * 5, key), (*x, u)


def float_dtype(value: Any) -> torch.dtype:
    """The torch dtype of a :class:`DType` value or member (for the scripts)."""
    return _TORCH_DTYPES[DType.coerce(value)]

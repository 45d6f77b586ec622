"""What the landers' native vector environments share: the autoreset modes, seeding, the reset
mask, the action batch's checks, ``call``/``get_attr``/``set_attr`` and the render plumbing.

A lander's vector environment subclasses :class:`LanderVectorEnvBase` and supplies its physics:
``_begin_episode`` (start sub-environment ``i``'s episode with parameters ``p``),
``_advance`` (one control step of the whole batch), ``_vector_infos`` (the ended
sub-environments' infos), ``_state_array`` (the live physical states), ``episode_info`` and
``_frame`` (sub-environment ``i``'s picture).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium import logger
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .domain import reset_options
from .observation import ObservationLayout

__all__ = ["LanderVectorEnvBase", "check_vector_arguments"]

_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)
_MODE_NAMES = "AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP or AutoresetMode.DISABLED"
#: A sub-environment's attributes (``call``) that ``set_attr`` cannot set.
_SUB_READ_ONLY = frozenset({"state", "action_space", "observation_space", "render",
                            "episode_info"})


def _same(a: Any, b: Any) -> bool:
    """Whether ``a`` and ``b`` are one value (the same object, or equal)."""
    if a is b:
        return True
    try:
        return type(a) is type(b) and bool(a == b)
    except (TypeError, ValueError):  # e.g. arrays of several elements
        return False


def check_vector_arguments(
    num_envs: Any, render_mode: str | None, render_modes: Sequence[str],
    autoreset_mode: AutoresetMode | str, parallel: Any,
) -> AutoresetMode:
    """The vector environment's own arguments checked (a one-line ValueError naming the bad
    one), and ``autoreset_mode`` as an :class:`AutoresetMode`."""
    if isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, (int, np.integer)) \
            or num_envs < 1:
        raise ValueError(f"num_envs = {num_envs!r} must be a positive integer")
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"render_mode = {render_mode!r} is not one of rgb_array or None")
    try:
        mode = AutoresetMode(autoreset_mode)
    except ValueError:
        raise ValueError(f"autoreset_mode = {autoreset_mode!r} must be {_MODE_NAMES}") from None
    if mode not in _MODES:
        raise ValueError(f"autoreset_mode = {autoreset_mode!r} must be {_MODE_NAMES}")
    if parallel is not None and not isinstance(parallel, (bool, np.bool_)):
        raise ValueError(f"parallel = {parallel!r} must be True, False or None")
    return mode


class LanderVectorEnvBase(VectorEnv):
    """The machinery of a lander's native vector environment (see
    :class:`~vrd_gym.envs.VRDLanderVectorEnv` for the conventions)."""

    #: The class of one sub-environment's parameters (``params``, ``options["params"]``).
    params_class: ClassVar[type]
    #: The width of one sub-environment's action.
    _action_dim: ClassVar[int]
    #: The registered id, named in the warning of a render without a render mode.
    _env_id: ClassVar[str]

    config: Any
    params: list[Any]

    def _init_batch(self, n: int, render_mode: str | None, mode: AutoresetMode) -> None:
        """Set the state every vector environment has (after ``self.config``)."""
        cfg = self.config
        self.num_envs = n
        self.max_episode_steps = cfg.max_episode_steps
        self.render_mode = render_mode
        self._autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_action_space = cfg.action_space()
        self.action_space = batch_space(self.single_action_space, n)
        self.single_observation_space = cfg.observation_space()
        self.observation_space = batch_space(self.single_observation_space, n)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._pending_resets = 0  # sub-environments that autoreset at the next step
        self._never = np.zeros(n, dtype=np.bool_)
        self._finished = np.zeros(n, dtype=np.bool_)  # (the disabled mode) ended, not reset
        self._n_finished = 0
        self._same_step = mode is AutoresetMode.SAME_STEP
        self._disabled = mode is AutoresetMode.DISABLED
        self._noise = cfg.sensor_noise
        self._reset_done = False
        self._last_obs = np.zeros((n, cfg.obs_dim), np.float32)
        # what ``set_attr`` gave each sub-environment that the vector environment does not have
        self._own_attrs: list[dict[str, Any]] = [{} for _ in range(n)]

    # ------------------------------------------------------------- the physics' hooks --
    def _begin_episode(self, i: int, p: Any, obs_row: np.ndarray,
                       rng: np.random.Generator) -> None:
        """Start sub-environment ``i``'s episode with parameters ``p``; its first observation
        (noise included) into ``obs_row``."""
        raise NotImplementedError

    def _advance(self, a: np.ndarray, skip: np.ndarray, obs: np.ndarray, rew: np.ndarray,
                 term: np.ndarray, trunc: np.ndarray) -> int:
        """One control step of the sub-environments not in ``skip`` (noise-free observations);
        the number that ended."""
        raise NotImplementedError

    def _vector_infos(self, ended: np.ndarray) -> dict[str, Any]:
        """The infos of the sub-environments ``ended`` in Gymnasium's vector form."""
        raise NotImplementedError

    @property
    def _state_array(self) -> np.ndarray:
        """The live physical states, a row per sub-environment."""
        raise NotImplementedError

    def episode_info(self, index: int) -> dict[str, Any]:
        """Every metric of sub-environment ``index``'s episode so far."""
        raise NotImplementedError

    def _frame(self, i: int) -> np.ndarray:
        raise NotImplementedError

    # --------------------------------------------------------------------------- API --
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            super().reset(seed=int(seed))
            seeds: list[int | None] = [int(seed) + i for i in range(n)]
        elif seed is None:
            super().reset(seed=None)
            seeds = [None] * n
        elif isinstance(seed, (bool, np.bool_)):
            raise ValueError(f"seed must be an int, None or {n} seeds (one per sub-environment); "
                             f"got {seed!r}")
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"seed must be an int, None or {n} seeds (one per sub-environment); "
                    f"got {len(seeds)}"
                )
        options = reset_options(options)
        per_env = self._per_env_params(options)
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},); "
                                 f"got {mask.dtype} of shape {mask.shape}")
        obs = np.empty((n, self.config.obs_dim), np.float32)
        if not self._reset_done:
            mask = np.ones(n, dtype=np.bool_)
        for i in range(n):
            if not mask[i]:  # not reset: its latest observation
                obs[i] = self._last_obs[i]
                continue
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
            self._reset_one(i, obs[i], options if per_env is None else
                            {**options, "params": per_env[i]})
        self._autoreset[mask] = False
        self._finished[mask] = False
        self._n_finished = int(self._finished.sum())
        self._pending_resets = int(self._autoreset.sum())
        self._reset_done = True
        self._last_obs = obs
        return obs, {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        a = actions
        if type(a) is not np.ndarray or a.shape != (n, self._action_dim) or a.dtype not in (
            np.float32, np.float64
        ) or not a.flags.c_contiguous:
            a = self._coerce_actions(actions)
        cfg = self.config
        obs = np.empty((n, cfg.obs_dim), np.float32)
        rew = np.zeros(n, np.float64)
        term = np.zeros(n, np.bool_)
        trunc = np.zeros(n, np.bool_)
        same_step = self._same_step
        disabled = self._disabled
        skip = self._never if same_step else self._finished if disabled else self._autoreset
        if not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a).all(axis=1) & ~skip)
            if bad.size:
                raise ValueError(f"actions of sub-environment(s) {bad.tolist()} are not finite")
        if disabled:
            if self._n_finished:
                obs[skip] = self._last_obs[skip]  # sitting out: the last observation
        elif self._pending_resets and not same_step:
            for i in np.flatnonzero(skip).tolist():
                self._reset_one(i, obs[i], None)
        n_ended = self._advance(a, skip, obs, rew, term, trunc)
        if self._noise is not None:
            for i in range(n):
                if not skip[i]:
                    rng = self._rngs[i]
                    if rng is None:  # (reset() gives every sub-environment its generator)
                        rng = self._rngs[i] = seeding.np_random(None)[0]
                    cfg.add_noise(obs[i], rng)
        infos: dict[str, Any] = {}
        done = term | trunc
        self._pending_resets = n_ended
        if n_ended:
            ended = np.flatnonzero(done)
            infos = self._vector_infos(ended)
            if same_step:
                final_obs = np.full(n, fill_value=None, dtype=object)
                for i in ended.tolist():
                    final_obs[i] = obs[i].copy()
                    self._reset_one(int(i), obs[i], None)
                infos = {"final_obs": final_obs, "_final_obs": done.copy(), "final_info": infos,
                         "_final_info": done.copy()}
        if disabled:
            if n_ended:
                self._finished = self._finished | done
                self._n_finished = int(self._finished.sum())
        else:
            self._autoreset = done if not same_step else self._never
        self._last_obs = obs
        return obs, rew, term, trunc, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            logger.warn(self._no_render_mode())
            return None
        return tuple(self._frame(i) for i in range(self.num_envs))

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Sub-environment ``i``'s attribute ``name`` for every ``i``, called with ``args`` and
        ``kwargs`` where it is a method, as ``gymnasium.vector.SyncVectorEnv.call`` does.

        A sub-environment is what a single environment would be: its own ``params``,
        ``np_random``, ``state``, ``action_space`` and ``observation_space`` (the single
        spaces), its methods ``render()`` (its frame, so that ``call("render")`` is
        ``render()``) and ``episode_info()``, the attributes that :meth:`set_attr` gave it, and
        the settings it shares with the others (those of the vector environment: ``config``,
        ``render_mode``, ``metadata``, ...). The vector environment's own methods (``reset``,
        ``step``, ``close``, ``quantities``, ...) act on every sub-environment at once and are
        called on it directly, not through ``call``.
        """
        results = []
        for i in range(self.num_envs):
            value = self._sub_attr(i, name)
            results.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Sub-environment ``i``'s attribute ``name`` for every ``i`` (see :meth:`call`)."""
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Set attribute ``name`` of the sub-environments: ``values`` a list or tuple of one
        value per sub-environment, or one value for all (``SyncVectorEnv.set_attr``).

        ``params`` and ``np_random`` are each sub-environment's own, as any attribute the
        vector environment does not have; a setting they share (an attribute of the vector
        environment, e.g. ``render_mode``) takes one value for all, and is set on the vector
        environment.
        """
        n = self.num_envs
        if not isinstance(values, (list, tuple)):
            values = [values for _ in range(n)]
        if len(values) != n:
            raise ValueError(
                "Values must be a list or tuple with length equal to the number of "
                f"environments. Got `{len(values)}` values for {n} environments."
            )
        self._set_sub_attr(name, dict(enumerate(values)))

    # ---------------------------------------------------------------------- extras --
    @property
    def autoreset_mode(self) -> AutoresetMode:
        """How ended sub-environments are reset (also ``metadata["autoreset_mode"]``)."""
        return self._autoreset_mode

    @property
    def observation_layout(self) -> ObservationLayout:
        """The observation's channels by name, with their scales (decode, encode)."""
        layout: ObservationLayout = self.config.observation_layout
        return layout

    # ---------------------------------------------------------------------- helpers --
    def _no_render_mode(self) -> str:
        return (
            "You are calling render method without specifying any render mode. You can specify "
            f'the render_mode at initialization, e.g. gym.make_vec("{self._env_id}", '
            'num_envs=2, render_mode="rgb_array")'
        )

    def _reset_one(self, i: int, obs_row: np.ndarray, options: dict[str, Any] | None) -> None:
        rng = self._rngs[i]
        if rng is None:
            rng = self._rngs[i] = seeding.np_random(None)[0]
        p = self.config.domain.sample(rng, options)
        self.params[i] = p
        self._begin_episode(i, p, obs_row, rng)

    def _per_env_params(self, options: dict[str, Any]) -> list[Any] | None:
        """``options["params"]`` as one parameter set per sub-environment, or None when it is a
        single one (or absent)."""
        given = options.get("params")
        kind = self.params_class.__name__
        if given is None or isinstance(given, self.params_class):
            return None
        if not isinstance(given, Sequence) or isinstance(given, str):
            raise ValueError(f"options['params'] must be a {kind} or a sequence of "
                             f"{self.num_envs} of them; got {type(given).__name__}")
        if len(given) != self.num_envs:
            raise ValueError(f"options['params'] must hold {self.num_envs} {kind} (one "
                             f"per sub-environment); got {len(given)}")
        return list(given)

    def _coerce_actions(self, actions: Any) -> np.ndarray:
        """``actions`` as a C-contiguous float array (num_envs, action width), or a ValueError:
        a batch of another shape is refused, never reshaped, and complex or non-numeric values
        are refused, never cast."""
        shape = (self.num_envs, self._action_dim)
        expected = f"a real array of shape {shape} (float32 or float64)"
        try:
            a = np.asarray(actions)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be {expected}; got a {type(actions).__name__} "
                             "that is not a rectangular array of numbers") from None
        if a.dtype.kind not in "iuf":
            raise ValueError(f"actions must be {expected}; got dtype {a.dtype}")
        if a.shape != shape:
            raise ValueError(f"actions must be {expected}; got shape {a.shape}")
        return np.ascontiguousarray(a, dtype=np.float64)

    def _sub_attr(self, i: int, name: str) -> Any:
        """Attribute ``name`` of sub-environment ``i`` (see :meth:`call`)."""
        own = self._own_attrs[i]
        if name in own:
            return own[name]
        if name == "params":
            return self.params[i]
        if name == "np_random":
            if self._rngs[i] is None:
                self._rngs[i] = seeding.np_random(None)[0]
            return self._rngs[i]
        if name == "state":
            return self._state_array[i].copy()
        if name == "action_space":
            return self.single_action_space
        if name == "observation_space":
            return self.single_observation_space
        if name == "render":
            return functools.partial(self._render_one, i)
        if name == "episode_info":
            return functools.partial(self.episode_info, i)
        try:
            value = getattr(self, name)
        except AttributeError:
            raise AttributeError(
                f"the sub-environments of {type(self).__name__} have no attribute {name!r}"
            ) from None
        if inspect.ismethod(value) and value.__self__ is self:
            raise AttributeError(
                f"{name!r} is a method of the vector environment, which acts on all its "
                f"sub-environments at once: call it as envs.{name}(...); the methods of a "
                "sub-environment are render and episode_info"
            )
        return value

    def _set_sub_attr(self, name: str, values: dict[int, Any]) -> None:
        """Set attribute ``name`` of sub-environment ``i`` to ``values[i]`` for each ``i`` of
        ``values`` (see :meth:`set_attr`)."""
        if name in _SUB_READ_ONLY:
            raise AttributeError(f"set_attr: a sub-environment's {name!r} cannot be set")
        if name == "params":
            for i, p in values.items():
                if not isinstance(p, self.params_class):
                    raise ValueError(f"set_attr: params must be {self.params_class.__name__}; "
                                     f"got {type(p).__name__} for sub-environment {i}")
            for i, p in values.items():
                self.params[i] = p
        elif name == "np_random":
            for i, rng in values.items():
                self._rngs[i] = rng
        elif any(name in own for own in self._own_attrs) or not hasattr(self, name):
            for i, value in values.items():
                self._own_attrs[i][name] = value
        else:
            shared = getattr(self, name)
            if inspect.ismethod(shared) and shared.__self__ is self:
                raise AttributeError(f"set_attr: {name!r} is a method of the vector environment")
            first = next(iter(values.values()))
            if len(values) != self.num_envs or not all(_same(v, first) for v in values.values()):
                raise ValueError(
                    f"set_attr: {name!r} is one setting of all {self.num_envs} "
                    f"sub-environments of {type(self).__name__}; give one value for all of them"
                )
            setattr(self, name, first)

    def _render_one(self, i: int) -> np.ndarray | None:
        """Sub-environment ``i``'s frame (what its single environment's ``render()`` gives)."""
        if self.render_mode is None:
            logger.warn(self._no_render_mode())
            return None
        return self._frame(i)

"""The native vector environment: N landers stepped by one compiled call per step."""

from __future__ import annotations

import functools
import inspect
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import logger
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..params import LanderParams
from ..physics import kernel as K
from ..physics.threads import Stepper
from ..simulation import DEFAULT_SIM_DT, LanderBatch, SimulationError
from . import _step as S
from ._config import (
    DEFAULT_C_MAX,
    DEFAULT_C_MIN,
    DEFAULT_CTRL_DT,
    DEFAULT_MAX_EPISODE_STEPS,
    DEFAULT_SETTLE_CLEARANCE,
    DEFAULT_SETTLE_ENERGY_FRACTION,
    DEFAULT_SETTLE_TIME,
    DEFAULT_WEIGHTS,
    EnvConfig,
    reset_options,
)
from .domain import DomainSpec
from .observation import ObservationLayout
from .render import LanderRenderer

__all__ = ["VRDLanderVectorEnv"]

#: From this many landers on, ``parallel=None`` lets the step use several threads when they are
#: faster (``vrd_gym.physics.threads.Stepper``); below it the threads' overhead outweighs
#: their share of the work (``python -m experiments.bench_env``).
PARALLEL_MIN_ENVS = 128

_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)
_MODE_NAMES = "AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP or AutoresetMode.DISABLED"
_NO_RENDER_MODE = (
    "You are calling render method without specifying any render mode. You can specify the "
    'render_mode at initialization, e.g. gym.make_vec("vrd_gym/VRDLander-v0", num_envs=2, '
    'render_mode="rgb_array")'
)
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


class VRDLanderVectorEnv(VectorEnv):
    """``num_envs`` independent :class:`~vrd_gym.envs.lander.VRDLanderEnv` landings at once.

    Every step advances all sub-environments in one compiled call. Each sub-environment has its
    own random generator, seeded ``seed + i`` by ``reset(seed=seed)`` (or from a list of
    seeds), from which it draws its own domain parameters and sensor noise exactly as a single
    environment does: the vector environment is bitwise identical to ``num_envs`` single
    environments reset with those seeds (observations, rewards, flags and infos).

    Autoreset is ``AutoresetMode.NEXT_STEP`` (declared in ``metadata["autoreset_mode"]`` and
    the attribute ``autoreset_mode``, as ``SyncVectorEnv`` has them): the
    step after a sub-environment terminates or truncates resets it, ignores its action, and
    returns its first observation with reward 0 and both flags False. ``autoreset_mode=
    AutoresetMode.SAME_STEP`` resets in the same step instead and puts the final observation
    and info in ``info["final_obs"]`` and ``info["final_info"]``, as Gymnasium's
    ``SyncVectorEnv`` does. ``AutoresetMode.DISABLED`` never resets by itself: a
    sub-environment whose episode has ended sits out the steps that follow (its action is
    ignored, it returns its last observation with reward 0 and both flags False, and costs no
    computation) until ``reset()`` resets it (with ``options["reset_mask"]``, only some);
    this is how :func:`vrd_gym.policies.rollout` runs a batch of episodes to their ends.
    Truncation at ``max_episode_steps`` (1500 by default, the registered limit) is done here,
    not by a wrapper.

    ``info`` is Gymnasium's vector form: for every key of a finishing sub-environment's
    ``info`` (the episode's metrics, see ``VRDLanderEnv``), an array over the sub-environments
    and a boolean mask ``"_key"``; steps where none finishes return an empty dict.

    All other arguments are those of ``VRDLanderEnv`` (``config=``, an
    :class:`~vrd_gym.envs.EnvConfig`, or the keywords, not both). ``parallel`` steps the
    landers on every available thread (True, ``vrd_gym.physics.threads``), on the calling thread
    alone (False), or (None, the default) from 128 landers on with whichever of those two was
    faster over the recent steps, so that other processes on the machine never make the threads
    lose; the results are the same in every case. The threads are plain Python threads that
    sleep between steps: a process that stepped the env may fork.
    ``reset(options=...)`` applies the options to every
    sub-environment's next episode (and takes ``"reset_mask"`` to reset only some, in the
    same-step and the disabled mode); ``options["params"]`` may be one
    :class:`~vrd_gym.params.LanderParams` for every sub-environment or a sequence of
    ``num_envs`` of them, one each.

    ``step`` takes an array of shape ``(num_envs, 2)`` of real numbers and refuses any other
    (a batch of another shape is never reshaped). ``call``, ``get_attr`` and ``set_attr`` reach
    the sub-environments as ``SyncVectorEnv``'s do (``call("render")`` gives the frames).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    #: The class of its configuration (``config=``).
    config_class = EnvConfig

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = DEFAULT_MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        parallel: bool | None = None,
        config: EnvConfig | None = None,
        action_mode: str = "damping+ratchet",
        spring: str | None = None,
        damped: bool | None = None,
        domain: DomainSpec = "nominal",
        drop_height: float | tuple[float, float] | None = None,
        touchdown_velocity: float | tuple[float, float] | None = None,
        params: LanderParams | None = None,
        c_min: float = DEFAULT_C_MIN,
        c_max: float = DEFAULT_C_MAX,
        ctrl_dt: float = DEFAULT_CTRL_DT,
        sim_dt: float = DEFAULT_SIM_DT,
        w_peak: float = DEFAULT_WEIGHTS["w_peak"],
        w_rebound: float = DEFAULT_WEIGHTS["w_rebound"],
        w_bottom: float = DEFAULT_WEIGHTS["w_bottom"],
        w_crash: float = DEFAULT_WEIGHTS["w_crash"],
        observe_params: bool = False,
        sensor_noise: float | Sequence[float] = 0.0,
        settle_time: float = DEFAULT_SETTLE_TIME,
        settle_energy_fraction: float = DEFAULT_SETTLE_ENERGY_FRACTION,
        settle_clearance: float = DEFAULT_SETTLE_CLEARANCE,
        damper_time_constant: float = 0.0,
        ratchet_delay: float = 0.0,
    ):
        if isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} must be a positive integer")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r} is not one of rgb_array or None")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode = {autoreset_mode!r} must be {_MODE_NAMES}") from None
        if mode not in _MODES:
            raise ValueError(f"autoreset_mode = {autoreset_mode!r} must be {_MODE_NAMES}")
        if parallel is not None and not isinstance(parallel, (bool, np.bool_)):
            raise ValueError(f"parallel must be True, False or None; got {parallel!r}")
        self.config = EnvConfig.resolve(
            config, action_mode=action_mode, spring=spring, damped=damped, domain=domain,
            drop_height=drop_height, touchdown_velocity=touchdown_velocity, params=params,
            c_min=c_min, c_max=c_max, ctrl_dt=ctrl_dt, sim_dt=sim_dt, w_peak=w_peak,
            w_rebound=w_rebound, w_bottom=w_bottom, w_crash=w_crash,
            observe_params=observe_params, sensor_noise=sensor_noise, settle_time=settle_time,
            settle_energy_fraction=settle_energy_fraction, settle_clearance=settle_clearance,
            max_episode_steps=max_episode_steps, damper_time_constant=damper_time_constant,
            ratchet_delay=ratchet_delay,
        )
        cfg = self.config
        n = int(num_envs)
        self.num_envs = n
        self.max_episode_steps = cfg.max_episode_steps
        self.render_mode = render_mode
        self._autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        if parallel is not None:
            parallel = bool(parallel)
        elif n < PARALLEL_MIN_ENVS:
            parallel = False
        self._stepper = Stepper(parallel=parallel)
        # one thread for good: the compiled step called directly (a small batch's step is a few
        # microseconds, and the stepper's Python would add to it)
        self._one_thread = not self._stepper.threaded and parallel is False
        self._n_blocks = K.n_blocks(n)
        #: True: several threads, False: one, None: whichever is faster (``_stepper.threaded``)
        self.parallel: bool | None = parallel
        self.single_action_space = cfg.action_space()
        self.action_space = batch_space(self.single_action_space, n)
        self.single_observation_space = cfg.observation_space()
        self.observation_space = batch_space(self.single_observation_space, n)

        base = cfg.domain.fixed_params
        self.params: list[LanderParams] = [base] * n
        self._batch = LanderBatch([base] * n, cfg.sim_dt)
        self._f = np.zeros((n, S.N_F))
        for i in range(n):
            cfg.fill_row(self._f[i], base)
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
        self._renderer: LanderRenderer | None = None
        self._view_height = np.ones(n)
        # what ``set_attr`` gave each sub-environment that the vector environment does not have
        self._own_attrs: list[dict[str, Any]] = [{} for _ in range(n)]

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
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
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
        if type(a) is not np.ndarray or a.shape != (n, 2) or a.dtype not in (
            np.float32, np.float64
        ) or not a.flags.c_contiguous:
            a = self._coerce_actions(actions)
        b = self._batch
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
        if self._one_thread:
            n_ended, n_bad = S.step_blocks(b.state, b.acc, b.param_rows, b.tables.array, self._f,
                                           a, skip, obs, rew, term, trunc, 0, self._n_blocks)
        else:
            n_ended, n_bad = S.step_batch(b.state, b.acc, b.param_rows, b.tables.array, self._f,
                                          a, skip, obs, rew, term, trunc, self._stepper)
        if n_bad:
            self._batch.check_finite()
            raise SimulationError("a lander's state stopped being finite")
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
            infos = cfg.vector_episode_infos(b, self._f, ended)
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
            logger.warn(_NO_RENDER_MODE)
            return None
        return tuple(self._frame(i) for i in range(self.num_envs))

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Sub-environment ``i``'s attribute ``name`` for every ``i``, called with ``args`` and
        ``kwargs`` where it is a method, as ``gymnasium.vector.SyncVectorEnv.call`` does.

        A sub-environment is what a single :class:`~vrd_gym.envs.lander.VRDLanderEnv` would be:
        its own ``params``, ``np_random``, ``state``, ``action_space`` and
        ``observation_space`` (the single spaces), its methods ``render()`` (its frame, so
        that ``call("render")`` is ``render()``) and ``episode_info()``, the attributes that
        :meth:`set_attr` gave it, and the settings it shares with the others (those of the
        vector environment: ``config``, ``render_mode``, ``metadata``, ...). The vector
        environment's own methods (``reset``, ``step``, ``close``, ``quantities``, ...) act on
        every sub-environment at once and are called on it directly, not through ``call``.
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

    def episode_info(self, index: int) -> dict[str, Any]:
        """Every metric of sub-environment ``index``'s episode so far."""
        return self.config.episode_info(self._batch, self._f, int(index))

    @property
    def state(self) -> np.ndarray:
        """The physical states, (num_envs, 4): y [m], y' [m/s], varphi [rad], varphi' [rad/s]."""
        return self._batch.state.copy()

    @property
    def observation_layout(self) -> ObservationLayout:
        """The observation's channels by name, with their scales (decode, encode)."""
        return self.config.observation_layout

    def quantities(self) -> dict[str, np.ndarray]:
        """The physical quantities of every sub-environment now, by name, arrays
        ``(num_envs,)`` in SI units (what a rollout's histories record):

        * ``t`` [s]: time since touchdown (control steps taken x ``ctrl_dt``);
        * ``y`` [m], ``vy`` [m/s]: the chassis' (hinge's) height and vertical velocity;
        * ``phi`` [rad]: the leg's deflection; ``theta`` [rad]: its angle to the horizontal;
        * ``acc`` [m/s^2]: the chassis' ``y''`` over the last control step (up > 0), 0 before
          the first;
        * ``damping`` [N m s/rad]: the hinge damping in force during the last step (passive plus
          commanded);
        * ``ratchet``: 1 if the ratchet was engaged during the last step, else 0.
        """
        st = self._batch.state
        f = self._f
        steps = f[:, S.F_STEPS]
        stepped = steps > 0.0
        acc = np.where(stepped, (st[:, 1] - f[:, S.F_VY0]) / f[:, S.F_CTRLDT], 0.0)
        return {
            "t": steps * f[:, S.F_CTRLDT],
            "y": st[:, 0].copy(),
            "vy": st[:, 1].copy(),
            "phi": st[:, 2].copy(),
            "theta": f[:, S.F_TH0] + st[:, 2],
            "acc": acc,
            "damping": f[:, S.F_CPASSIVE] + f[:, S.F_C_NOW],
            "ratchet": f[:, S.F_RATCHET_NOW].copy(),
        }

    # ---------------------------------------------------------------------- helpers --
    def _reset_one(self, i: int, obs_row: np.ndarray, options: dict[str, Any] | None) -> None:
        rng = self._rngs[i]
        if rng is None:
            rng = self._rngs[i] = seeding.np_random(None)[0]
        cfg = self.config
        p = cfg.domain.sample(rng, options)
        self.params[i] = p
        self._batch.reset_one(i, p)
        cfg.fill_row(self._f[i], p)
        S.reset_obs(self._batch.state, self._batch.acc, self._f, i, obs_row)
        if self._noise is not None:
            cfg.add_noise(obs_row, rng)
        y_td = float(self._batch.state0[i, 0])
        self._view_height[i] = min(max(y_td + min(p.effective_drop_height_m, 1.0) + 0.15, 0.45),
                                   1.4)

    def _per_env_params(self, options: dict[str, Any]) -> list[LanderParams] | None:
        """``options["params"]`` as one parameter set per sub-environment, or None when it is a
        single one (or absent)."""
        given = options.get("params")
        if given is None or isinstance(given, LanderParams):
            return None
        if not isinstance(given, Sequence) or isinstance(given, str):
            raise ValueError("options['params'] must be a LanderParams or a sequence of "
                             f"{self.num_envs} of them; got {type(given).__name__}")
        if len(given) != self.num_envs:
            raise ValueError(f"options['params'] must hold {self.num_envs} LanderParams (one "
                             f"per sub-environment); got {len(given)}")
        return list(given)

    def _coerce_actions(self, actions: Any) -> np.ndarray:
        """``actions`` as a C-contiguous float array (num_envs, 2), or a ValueError: a batch of
        another shape is refused, never reshaped, and complex or non-numeric values are refused,
        never cast."""
        expected = f"a real array of shape ({self.num_envs}, 2) (float32 or float64)"
        try:
            a = np.asarray(actions)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be {expected}; got a {type(actions).__name__} "
                             "that is not a rectangular array of numbers") from None
        if a.dtype.kind not in "iuf":
            raise ValueError(f"actions must be {expected}; got dtype {a.dtype}")
        if a.shape != (self.num_envs, 2):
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
            return self._batch.state[i].copy()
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
                if not isinstance(p, LanderParams):
                    raise ValueError(f"set_attr: params must be LanderParams; got "
                                     f"{type(p).__name__} for sub-environment {i}")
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
            logger.warn(_NO_RENDER_MODE)
            return None
        return self._frame(i)

    def _frame(self, i: int) -> np.ndarray:
        if self._renderer is None:
            self._renderer = LanderRenderer()
        st = self._batch.state[i]
        acc = self._batch.acc[i]
        row = self._f[i]
        limit = self.config.max_episode_steps or 10_000
        return self._renderer.draw(
            self.params[i],
            float(st[K.State.Y]),
            float(st[K.State.PHI]),
            ground_force=float(acc[K.Acc.FN]),
            peak_ground_force=max(float(acc[K.Acc.PEAK_FN]), 0.0),
            damping_fraction=float((row[S.EnvRow.C_NOW] - row[S.EnvRow.CMIN])
                                   / (row[S.EnvRow.CMAX] - row[S.EnvRow.CMIN])),
            ratchet=bool(row[S.EnvRow.RATCHET_NOW]),
            time_fraction=float(acc[K.Acc.T] / (limit * self.config.ctrl_dt)),
            view_height_m=float(self._view_height[i]),
        )

"""The planar lander's native vector environment: N landers stepped by one kernel call per step."""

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

from ...params_planar import PlanarLanderParams
from ...physics import planar_kernel as PK
from ...simulation_planar import DEFAULT_PLANAR_SIM_DT
from .._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT, reset_options
from ..domain import DomainSpec
from ..observation import ObservationLayout
from ..vector import _MODE_NAMES, _MODES, _same
from . import _step as S
from .config import (
    DEFAULT_DAMPER_TIME_CONSTANT_S,
    DEFAULT_DEPARTURE_HEIGHT_M,
    DEFAULT_PLANAR_MAX_EPISODE_STEPS,
    DEFAULT_PLANAR_SENSOR_NOISE,
    DEFAULT_PLANAR_WEIGHTS,
    DEFAULT_RATCHET_DELAY_S,
    PlanarEnvConfig,
)
from .core import PlanarCore
from .render import PlanarRenderer, frame_of

__all__ = ["VRDPlanarLanderVectorEnv"]

_NO_RENDER_MODE = (
    "You are calling render method without specifying any render mode. You can specify the "
    'render_mode at initialization, e.g. gym.make_vec("vrd_gym/VRDPlanarLander-v0", num_envs=2, '
    'render_mode="rgb_array")')
_SUB_READ_ONLY = frozenset({"state", "action_space", "observation_space", "render",
                            "episode_info"})


class VRDPlanarLanderVectorEnv(VectorEnv):
    """``num_envs`` independent :class:`~vrd_gym.envs.planar.VRDPlanarLanderEnv` landings at once.

    The conventions of :class:`~vrd_gym.envs.VRDLanderVectorEnv`: each sub-environment has its
    own generator, seeded ``seed + i`` by ``reset(seed=seed)`` (or from a list of seeds), and
    the vector environment is bitwise identical to ``num_envs`` single environments reset with
    those seeds (observations, rewards, flags, infos). ``autoreset_mode``:
    ``AutoresetMode.NEXT_STEP`` (default; the step after an episode's end resets that
    sub-environment, ignores its action and returns its first observation with reward 0 and
    both flags False), ``SAME_STEP`` (reset in the same step; the final observation and info in
    ``info["final_obs"]`` and ``info["final_info"]``, as ``SyncVectorEnv``) or ``DISABLED`` (an
    ended sub-environment sits out the others' steps, returning its last observation with reward
    0, until ``reset(options={"reset_mask": ...})``; what :func:`vrd_gym.policies.rollout`
    uses). Infos are Gymnasium's vector form (an array and a ``"_key"`` mask per key) at the
    steps where an episode ends, else empty. ``reset(options=...)`` applies to every
    sub-environment's next episode; ``options["params"]`` is one
    :class:`~vrd_gym.params_planar.PlanarLanderParams` for all or a sequence of ``num_envs``.
    ``step`` takes an array ``(num_envs, 4)`` of real numbers and refuses any other.
    ``call``, ``get_attr`` and ``set_attr`` reach the sub-environments as ``SyncVectorEnv``'s
    do. ``parallel`` is accepted for the interface of the first vector environment: the planar
    kernel spreads batches of more than ``planar_kernel.PARALLEL_THRESHOLD`` landers over its
    threads by itself (the same numbers either way).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50,
                "autoreset_mode": AutoresetMode.NEXT_STEP}
    #: The class of its configuration (``config=``).
    config_class = PlanarEnvConfig

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = DEFAULT_PLANAR_MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        parallel: bool | None = None,
        config: PlanarEnvConfig | None = None,
        action_mode: str = "damping+ratchet",
        spring: str | None = None,
        damped: bool | None = None,
        domain: DomainSpec = "nominal",
        drop_height: float | tuple[float, float] | None = None,
        touchdown_velocity: float | tuple[float, float] | None = None,
        params: PlanarLanderParams | None = None,
        c_min: float = DEFAULT_C_MIN,
        c_max: float = DEFAULT_C_MAX,
        ctrl_dt: float = DEFAULT_CTRL_DT,
        sim_dt: float = DEFAULT_PLANAR_SIM_DT,
        damper_time_constant: float = DEFAULT_DAMPER_TIME_CONSTANT_S,
        ratchet_delay: float = DEFAULT_RATCHET_DELAY_S,
        w_peak: float = DEFAULT_PLANAR_WEIGHTS["w_peak"],
        w_rebound: float = DEFAULT_PLANAR_WEIGHTS["w_rebound"],
        w_bottom: float = DEFAULT_PLANAR_WEIGHTS["w_bottom"],
        w_slide: float = DEFAULT_PLANAR_WEIGHTS["w_slide"],
        w_fail: float = DEFAULT_PLANAR_WEIGHTS["w_fail"],
        observe_params: bool = False,
        sensor_noise: float | Sequence[float] = DEFAULT_PLANAR_SENSOR_NOISE,
        departure_height: float = DEFAULT_DEPARTURE_HEIGHT_M,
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
            raise ValueError(f"parallel = {parallel!r} must be True, False or None")
        self.config = PlanarEnvConfig.resolve(
            config, action_mode=action_mode, spring=spring, damped=damped, domain=domain,
            drop_height=drop_height, touchdown_velocity=touchdown_velocity, params=params,
            c_min=c_min, c_max=c_max, ctrl_dt=ctrl_dt, sim_dt=sim_dt,
            damper_time_constant=damper_time_constant, ratchet_delay=ratchet_delay,
            w_peak=w_peak, w_rebound=w_rebound, w_bottom=w_bottom, w_slide=w_slide,
            w_fail=w_fail, observe_params=observe_params, sensor_noise=sensor_noise,
            departure_height=departure_height, max_episode_steps=max_episode_steps,
        )
        cfg = self.config
        n = int(num_envs)
        self.num_envs = n
        self.max_episode_steps = cfg.max_episode_steps
        self.render_mode = render_mode
        self.parallel = parallel
        self._autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_action_space = cfg.action_space()
        self.action_space = batch_space(self.single_action_space, n)
        self.single_observation_space = cfg.observation_space()
        self.observation_space = batch_space(self.single_observation_space, n)
        self._core = PlanarCore(n, cfg)
        self.params: list[PlanarLanderParams] = list(self._core.params)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._pending_resets = 0
        self._never = np.zeros(n, dtype=np.bool_)
        self._finished = np.zeros(n, dtype=np.bool_)
        self._n_finished = 0
        self._same_step = mode is AutoresetMode.SAME_STEP
        self._disabled = mode is AutoresetMode.DISABLED
        self._noise = cfg.sensor_noise
        self._reset_done = False
        self._last_obs = np.zeros((n, cfg.obs_dim), np.float32)
        self._renderer: PlanarRenderer | None = None
        self._own_attrs: list[dict[str, Any]] = [{} for _ in range(n)]

    # --------------------------------------------------------------------------- API --
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            super().reset(seed=int(seed))
            seeds: list[int | None] = [int(seed) + i for i in range(n)]
        elif seed is None:
            super().reset(seed=None)
            seeds = [None] * n
        elif isinstance(seed, (bool, np.bool_)):
            raise ValueError(f"seed must be an int, None or {n} seeds (one per "
                             f"sub-environment); got {seed!r}")
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int, None or {n} seeds (one per "
                                 f"sub-environment); got {len(seeds)}")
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
            if not mask[i]:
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

    def step(self, actions: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        a = actions
        if type(a) is not np.ndarray or a.shape != (n, 4) or a.dtype not in (
                np.float32, np.float64) or not a.flags.c_contiguous:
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
                obs[skip] = self._last_obs[skip]
        elif self._pending_resets and not same_step:
            for k in np.flatnonzero(skip):
                self._reset_one(int(k), obs[k], None)
        n_ended = self._core.step(a, skip, obs, rew, term, trunc)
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
                for k in ended:
                    final_obs[k] = obs[k].copy()
                    self._reset_one(int(k), obs[k], None)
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
        ``kwargs`` where it is a method (``SyncVectorEnv.call``): its own ``params``,
        ``np_random``, ``state``, single spaces, ``render()`` and ``episode_info()``, what
        :meth:`set_attr` gave it, and the settings all share."""
        results = []
        for i in range(self.num_envs):
            value = self._sub_attr(i, name)
            results.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        return self.call(name)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """Set attribute ``name`` of the sub-environments (one value each, or one for all)."""
        n = self.num_envs
        if not isinstance(values, (list, tuple)):
            values = [values for _ in range(n)]
        if len(values) != n:
            raise ValueError(
                "Values must be a list or tuple with length equal to the number of "
                f"environments. Got `{len(values)}` values for {n} environments.")
        self._set_sub_attr(name, dict(enumerate(values)))

    # ---------------------------------------------------------------------- extras --
    @property
    def autoreset_mode(self) -> AutoresetMode:
        return self._autoreset_mode

    def episode_info(self, index: int) -> dict[str, Any]:
        """Every metric of sub-environment ``index``'s episode so far."""
        return self._core.episode_info(int(index))

    @property
    def state(self) -> np.ndarray:
        """The physical states, (num_envs, N_STATE), columns ``planar_kernel.STATE``."""
        return self._core.batch.state.copy()

    @property
    def observation_layout(self) -> ObservationLayout:
        return self.config.observation_layout

    def quantities(self) -> dict[str, np.ndarray]:
        """The physical quantities of every sub-environment now, by name, arrays
        ``(num_envs,)`` in SI units (what a rollout's histories record): ``t`` [s] (time since
        the first contact), ``x``, ``y`` [m] (the hinge plane's centre), ``pitch`` [rad],
        ``phi1``, ``phi23`` [rad] (the legs' deflections), ``vx``, ``vy`` [m/s], ``pitch_rate``
        [rad/s], ``damping1``, ``damping23`` [N m s/rad] (in force during the last step,
        passive plus commanded), ``ratchet1``, ``ratchet23`` (0/1), ``fn1``, ``fn23`` [N] (the
        normal force at foot 1 and at each of feet 2-3)."""
        b = self._core.batch
        st = b.state
        f = self._core.f
        R = S.PlanarRow
        return {
            "t": b.acc[:, PK.ACC.T].copy(),
            "x": st[:, PK.STATE.X].copy(),
            "y": st[:, PK.STATE.Y].copy(),
            "pitch": st[:, PK.STATE.PITCH].copy(),
            "phi1": st[:, PK.STATE.PHI1].copy(),
            "phi23": st[:, PK.STATE.PHI23].copy(),
            "vx": st[:, PK.STATE.VX].copy(),
            "vy": st[:, PK.STATE.VY].copy(),
            "pitch_rate": st[:, PK.STATE.VPITCH].copy(),
            "damping1": f[:, R.CPASSIVE] + f[:, R.C1_NOW],
            "damping23": f[:, R.CPASSIVE] + f[:, R.C23_NOW],
            "ratchet1": f[:, R.R1_NOW].copy(),
            "ratchet23": f[:, R.R23_NOW].copy(),
            "fn1": np.maximum(b.acc[:, PK.ACC.FN1], 0.0),
            "fn23": np.maximum(b.acc[:, PK.ACC.FN23], 0.0),
        }

    # ---------------------------------------------------------------------- helpers --
    def _vector_infos(self, ended: np.ndarray) -> dict[str, Any]:
        """The infos of the sub-environments ``ended`` in Gymnasium's vector form (each
        computed as the single environment computes its own)."""
        n = self.num_envs
        rows = {int(i): self._core.episode_info(int(i)) for i in ended}
        first = next(iter(rows.values()))
        out: dict[str, Any] = {}
        mask = np.zeros(n, dtype=np.bool_)
        mask[ended] = True
        for key, value in first.items():
            dtype = np.bool_ if isinstance(value, bool) else np.float64
            arr: np.ndarray = np.zeros(n, dtype=dtype)
            for i, info in rows.items():
                arr[i] = info[key]
            out[key] = arr
            out[f"_{key}"] = mask.copy()
        return out

    def _reset_one(self, i: int, obs_row: np.ndarray, options: dict[str, Any] | None) -> None:
        rng = self._rngs[i]
        if rng is None:
            rng = self._rngs[i] = seeding.np_random(None)[0]
        cfg = self.config
        p = cfg.domain.sample(rng, options)
        self.params[i] = p
        self._core.reset_one(i, p, obs_row)
        cfg.add_noise(obs_row, rng)

    def _per_env_params(self, options: dict[str, Any]) -> list[PlanarLanderParams] | None:
        given = options.get("params")
        if given is None or isinstance(given, PlanarLanderParams):
            return None
        if not isinstance(given, Sequence) or isinstance(given, str):
            raise ValueError("options['params'] must be a PlanarLanderParams or a sequence of "
                             f"{self.num_envs} of them; got {type(given).__name__}")
        if len(given) != self.num_envs:
            raise ValueError(f"options['params'] must hold {self.num_envs} PlanarLanderParams "
                             f"(one per sub-environment); got {len(given)}")
        return list(given)

    def _coerce_actions(self, actions: Any) -> np.ndarray:
        expected = f"a real array of shape ({self.num_envs}, 4) (float32 or float64)"
        try:
            a = np.asarray(actions)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be {expected}; got a {type(actions).__name__} "
                             "that is not a rectangular array of numbers") from None
        if a.dtype.kind not in "iuf":
            raise ValueError(f"actions must be {expected}; got dtype {a.dtype}")
        if a.shape != (self.num_envs, 4):
            raise ValueError(f"actions must be {expected}; got shape {a.shape}")
        return np.ascontiguousarray(a, dtype=np.float64)

    def _sub_attr(self, i: int, name: str) -> Any:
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
            return self._core.batch.state[i].copy()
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
                "sub-environment are render and episode_info")
        return value

    def _set_sub_attr(self, name: str, values: dict[int, Any]) -> None:
        if name in _SUB_READ_ONLY:
            raise AttributeError(f"set_attr: a sub-environment's {name!r} cannot be set")
        if name == "params":
            for i, p in values.items():
                if not isinstance(p, PlanarLanderParams):
                    raise ValueError(f"set_attr: params must be PlanarLanderParams; got "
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
                    f"sub-environments of {type(self).__name__}; give one value for all of them")
            setattr(self, name, first)

    def _render_one(self, i: int) -> np.ndarray | None:
        if self.render_mode is None:
            logger.warn(_NO_RENDER_MODE)
            return None
        return self._frame(i)

    def _frame(self, i: int) -> np.ndarray:
        if self._renderer is None:
            self._renderer = PlanarRenderer()
        return frame_of(self._renderer, self._core, i)

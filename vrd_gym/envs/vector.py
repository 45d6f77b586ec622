"""The native vector environment: N landers stepped by one compiled call per step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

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
)
from ._vector_base import LanderVectorEnvBase, check_vector_arguments
from .domain import DomainSpec
from .render import LanderRenderer

__all__ = ["VRDLanderVectorEnv"]

#: From this many landers on, ``parallel=None`` lets the step use several threads when they are
#: faster (``vrd_gym.physics.threads.Stepper``); below it the threads' overhead outweighs
#: their share of the work (``python -m experiments.bench_env``).
PARALLEL_MIN_ENVS = 128


# (VectorEnv named as a direct base too: clients such as skrl tell a Gymnasium vector env by
# its class's direct bases)
class VRDLanderVectorEnv(LanderVectorEnvBase, VectorEnv):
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
    #: The class of a sub-environment's parameters.
    params_class = LanderParams
    _action_dim = 2
    _env_id = "vrd_gym/VRDLander-v0"
    config: EnvConfig
    params: list[LanderParams]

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
        mode = check_vector_arguments(num_envs, render_mode, self.metadata["render_modes"],
                                      autoreset_mode, parallel)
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
        self._init_batch(n, render_mode, mode)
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

        base = cfg.domain.fixed_params
        self.params = [base] * n
        self._batch = LanderBatch([base] * n, cfg.sim_dt)
        self._f = np.zeros((n, S.N_F))
        for i in range(n):
            cfg.fill_row(self._f[i], base)
        self._renderer: LanderRenderer | None = None
        self._view_height = np.ones(n)

    # ------------------------------------------------------------------- the physics --
    def _advance(self, a: np.ndarray, skip: np.ndarray, obs: np.ndarray, rew: np.ndarray,
                 term: np.ndarray, trunc: np.ndarray) -> int:
        b = self._batch
        if self._one_thread:
            n_ended, n_bad = S.step_blocks(b.state, b.acc, b.param_rows, b.tables.array, self._f,
                                           a, skip, obs, rew, term, trunc, 0, self._n_blocks)
        else:
            n_ended, n_bad = S.step_batch(b.state, b.acc, b.param_rows, b.tables.array, self._f,
                                          a, skip, obs, rew, term, trunc, self._stepper)
        if n_bad:
            self._batch.check_finite()
            raise SimulationError("a lander's state stopped being finite")
        return int(n_ended)

    def _vector_infos(self, ended: np.ndarray) -> dict[str, Any]:
        return self.config.vector_episode_infos(self._batch, self._f, ended)

    @property
    def _state_array(self) -> np.ndarray:
        return self._batch.state

    # ---------------------------------------------------------------------- extras --
    def episode_info(self, index: int) -> dict[str, Any]:
        """Every metric of sub-environment ``index``'s episode so far."""
        return self.config.episode_info(self._batch, self._f, int(index))

    @property
    def state(self) -> np.ndarray:
        """The physical states, (num_envs, 4): y [m], y' [m/s], varphi [rad], varphi' [rad/s]."""
        return self._batch.state.copy()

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
    def _begin_episode(self, i: int, p: LanderParams, obs_row: np.ndarray,
                       rng: np.random.Generator) -> None:
        cfg = self.config
        self._batch.reset_one(i, p)
        cfg.fill_row(self._f[i], p)
        S.reset_obs(self._batch.state, self._batch.acc, self._f, i, obs_row)
        if self._noise is not None:
            cfg.add_noise(obs_row, rng)
        y_td = float(self._batch.state0[i, 0])
        self._view_height[i] = min(max(y_td + min(p.effective_drop_height_m, 1.0) + 0.15, 0.45),
                                   1.4)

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

"""The planar lander's native vector environment: N landers stepped by one kernel call per step."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from ...params_planar import PlanarLanderParams
from ...physics import planar_kernel as PK
from ...simulation_planar import DEFAULT_PLANAR_SIM_DT
from .._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT
from .._vector_base import LanderVectorEnvBase, check_vector_arguments
from ..domain import DomainSpec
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


# (VectorEnv named as a direct base too: clients such as skrl tell a Gymnasium vector env by
# its class's direct bases)
class VRDPlanarLanderVectorEnv(LanderVectorEnvBase, VectorEnv):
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
    #: The class of a sub-environment's parameters.
    params_class = PlanarLanderParams
    _action_dim = 4
    _env_id = "vrd_gym/VRDPlanarLander-v0"
    config: PlanarEnvConfig
    params: list[PlanarLanderParams]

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
        mode = check_vector_arguments(num_envs, render_mode, self.metadata["render_modes"],
                                      autoreset_mode, parallel)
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
        self._init_batch(n, render_mode, mode)
        self.parallel = parallel
        self._core = PlanarCore(n, cfg)
        self.params = list(self._core.params)
        self._renderer: PlanarRenderer | None = None

    # ------------------------------------------------------------------- the physics --
    def _advance(self, a: np.ndarray, skip: np.ndarray, obs: np.ndarray, rew: np.ndarray,
                 term: np.ndarray, trunc: np.ndarray) -> int:
        return self._core.step(a, skip, obs, rew, term, trunc)

    @property
    def _state_array(self) -> np.ndarray:
        return self._core.batch.state

    # ---------------------------------------------------------------------- extras --
    def episode_info(self, index: int) -> dict[str, Any]:
        """Every metric of sub-environment ``index``'s episode so far."""
        return self._core.episode_info(int(index))

    @property
    def state(self) -> np.ndarray:
        """The physical states, (num_envs, N_STATE), columns ``planar_kernel.STATE``."""
        return self._core.batch.state.copy()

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

    def _begin_episode(self, i: int, p: PlanarLanderParams, obs_row: np.ndarray,
                       rng: np.random.Generator) -> None:
        self._core.reset_one(i, p, obs_row)
        self.config.add_noise(obs_row, rng)

    def _frame(self, i: int) -> np.ndarray:
        if self._renderer is None:
            self._renderer = PlanarRenderer()
        return frame_of(self._renderer, self._core, i)

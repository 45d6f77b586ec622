"""The batch of planar landers behind both planar environments.

:class:`PlanarCore` holds N landers (a :class:`~vrd_gym.simulation_planar.PlanarLanderBatch`)
with their rows of the compiled control step, and steps them: the single environment is a core
of one, the vector environment a core of N, and both run exactly this code, so that they give
the same numbers to the bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...params_planar import PlanarLanderParams
from ...physics import planar_kernel as PK
from ...physics.planar_metrics import CONST
from ...simulation import SimulationError
from ...simulation_planar import PlanarLanderBatch
from . import _step as S
from .config import PlanarEnvConfig

__all__ = ["PlanarCore"]


class PlanarCore:
    """N planar landers and their control-step rows under one configuration."""

    def __init__(self, n: int, config: PlanarEnvConfig):
        self.config = config
        base = config.domain.fixed_params
        self.batch = PlanarLanderBatch([base] * n, config.sim_dt)
        self.f = np.zeros((n, S.N_F))
        self.active = np.zeros(n, dtype=np.bool_)
        self.geo = np.zeros((n, 8))
        self._geo1 = np.zeros((1, 8))
        for i in range(n):
            config.fill_row(self.f[i], base, self.batch.constants[i])

    @property
    def n(self) -> int:
        return self.f.shape[0]

    @property
    def params(self) -> list[PlanarLanderParams]:
        return self.batch.params

    def reset_one(self, i: int, p: PlanarLanderParams, obs_row: np.ndarray) -> None:
        """Lander ``i`` at its first foot contact with parameters ``p``; its observation into
        ``obs_row`` (noise not added)."""
        b = self.batch
        b.reset_one(i, p)
        if not b.constants[i, CONST.BEST_POSSIBLE] > 0.0:
            raise ValueError(
                "the lander's centre of mass does not approach the ground at touchdown (normal "
                f"speed {b.constants[i, CONST.TOUCHDOWN_NORMAL_SPEED]:.6g} m/s): the reward is "
                "normalised by v_n^2 / (2 Y), which needs one; valid: a touchdown speed "
                "(touchdown_velocity_m_s, drop_height_m) above the horizontal velocity's share "
                f"along the slope normal (parameters {p.to_dict()})")
        self.config.fill_row(self.f[i], p, b.constants[i])
        S.reset_obs(b.state, b.param_rows, self.f, i, obs_row, self._geo1)

    def step(self, actions: np.ndarray, skip: np.ndarray, obs: np.ndarray, rew: np.ndarray,
             term: np.ndarray, trunc: np.ndarray) -> int:
        """One control step of every lander ``skip`` spares; returns the episodes that ended.
        Raises ValueError (a non-finite action) or SimulationError (a non-finite state)."""
        b = self.batch
        if S.apply_actions(b.state, self.f, actions, skip, b.controls, self.active):
            bad = np.flatnonzero(self.f[:, S.PlanarRow.STATUS] == 2.0)
            self.f[bad, S.PlanarRow.STATUS] = 0.0
            raise ValueError(f"actions of sub-environment(s) {bad.tolist()} are not finite "
                             "(the damping and the ratchet commands)")
        PK.step_batch(b.state, b.acc, b.param_rows, b.tables.array, b.controls,
                      int(self.config.n_substeps), self.config.sim_dt, self.active)
        ended, bad = S.outcomes(b.state, b.acc, b.param_rows, self.f, obs, rew, term, trunc,
                                self.geo)
        if bad:
            b.check_finite()
            raise SimulationError("a planar lander's state stopped being finite")
        return int(ended)

    def episode_info(self, i: int) -> dict[str, Any]:
        return self.config.episode_info(self.batch, self.f, i)

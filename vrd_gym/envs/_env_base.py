"""What the landers' single environments share: the render mode's check, ``render`` (a frame,
or a window in the human mode), ``close``, the observation's layout and the info of a step that
ends (or follows the end of) an episode."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import logger

from .observation import ObservationLayout
from .render import HumanViewer

__all__ = ["LanderEnvBase"]


class LanderEnvBase(gym.Env[np.ndarray, np.ndarray]):
    """The machinery of a lander's single environment; a lander supplies ``episode_info`` and
    ``_frame`` (its picture now)."""

    #: The registered id, named in the warning of a render without a render mode.
    _env_id: ClassVar[str]
    config: Any
    _viewer: HumanViewer | None
    _done: bool
    _warned_done: bool

    def _set_render_mode(self, render_mode: str | None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r} is not one of "
                f"{', '.join(self.metadata['render_modes'])} or None"
            )
        self.render_mode = render_mode
        self._viewer = None

    def episode_info(self) -> dict[str, Any]:
        """Every metric of the episode so far (what the last step's ``info`` holds)."""
        raise NotImplementedError

    def _frame(self) -> np.ndarray:
        raise NotImplementedError

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            logger.warn(
                "You are calling render method without specifying any render mode. You can "
                f'specify the render_mode at initialization, e.g. gym.make("{self._env_id}", '
                'render_mode="rgb_array")'
            )
            return None
        frame = self._frame()
        if self.render_mode == "rgb_array":
            return frame
        if self._viewer is None:
            self._viewer = HumanViewer(fps=self.metadata["render_fps"])
        self._viewer.show(frame)
        return None

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    @property
    def observation_layout(self) -> ObservationLayout:
        """The observation's channels by name, with their scales (decode, encode)."""
        layout: ObservationLayout = self.config.observation_layout
        return layout

    def _last_step_info(self) -> dict[str, Any]:
        if self._done and not self._warned_done:
            self._warned_done = True
            logger.warn(
                "You are calling 'step()' even though this environment has already returned "
                "terminated = True or truncated = True. You should always call 'reset()' once "
                "you receive it; the rewards of further steps are not part of the episode."
            )
        self._done = True
        return self.episode_info()

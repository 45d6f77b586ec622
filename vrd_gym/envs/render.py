"""Drawing the lander without a display: a small numpy rasteriser, and a window for "human".

:class:`LanderRenderer` draws a side view of the one-third model as a symmetric lander (the
model's leg mirrored): the chassis, the two legs, the drum at each hinge (its colour is the
damping in force, a red pawl shows the ratchet engaged), the ground, and on the right a gauge of
the ground force relative to the force of the best constant deceleration (the tick), with the
episode's peak marked. A bar along the top shows the time since touchdown. Frames are
``(height, width, 3)`` uint8 arrays and take well under a millisecond to a few milliseconds.

:class:`HumanViewer` shows frames in a window: with pygame when it is installed, else with
matplotlib, and only when a display exists.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import numpy as np
from gymnasium import logger

from ..params import LanderParams

__all__ = ["HumanViewer", "LanderRenderer", "display_available"]

_SKY_TOP = np.array([24, 30, 58], np.float32)
_SKY_BOTTOM = np.array([92, 112, 160], np.float32)
_GROUND = np.array([120, 96, 72], np.uint8)
_GROUND_LINE = np.array([70, 52, 38], np.uint8)
_CHASSIS = np.array([210, 210, 220], np.uint8)
_PAYLOAD = np.array([240, 190, 60], np.uint8)
_LEG = np.array([235, 235, 235], np.uint8)
_FOOT = np.array([60, 60, 60], np.uint8)
_PAWL = np.array([230, 40, 40], np.uint8)
_GAUGE_BG = np.array([40, 40, 48], np.uint8)
_GAUGE_OK = np.array([80, 200, 110], np.uint8)
_GAUGE_HIGH = np.array([230, 70, 60], np.uint8)
_TICK = np.array([255, 255, 255], np.uint8)
_PEAK = np.array([255, 220, 0], np.uint8)
_TIME = np.array([150, 150, 170], np.uint8)

#: Half the distance between the two hinges of the drawn lander [m] (drawing only).
_HINGE_HALF_SPAN_M = 0.045
#: The gauge's full scale, in multiples of the best constant deceleration's force.
_GAUGE_FULL_SCALE = 4.0


def display_available() -> bool:
    """Whether a window can be opened: a display (always on macOS and Windows, a display server
    on Linux) and pygame or an interactive matplotlib backend to draw in it."""
    if sys.platform not in ("darwin", "win32") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return False
    return _window_backend() is not None


def _window_backend() -> str | None:
    try:
        import pygame  # noqa: F401, PLC0415 (optional: only for a window)

        return "pygame"
    except ImportError:
        pass
    try:
        import matplotlib  # noqa: PLC0415 (optional: only for a window)
        from matplotlib.backends import BackendFilter, backend_registry  # noqa: PLC0415

        backend = matplotlib.get_backend()
        interactive = {b.lower() for b in backend_registry.list_builtin(BackendFilter.INTERACTIVE)}
        return "matplotlib" if backend.lower() in interactive else None
    except ImportError:
        return None


class LanderRenderer:
    """A numpy rasteriser of the lander; one instance per environment (it keeps its canvas)."""

    def __init__(self, width: int = 480, height: int = 360):
        if width < 64 or height < 64:
            raise ValueError(f"the frame must be at least 64 x 64 pixels; got {width} x {height}")
        self.width = int(width)
        self.height = int(height)
        self.ground_row = int(self.height * 0.86)
        self.gauge_col = self.width - 34
        t = np.linspace(0.0, 1.0, self.ground_row, dtype=np.float32)[:, None]
        sky = (_SKY_TOP * (1 - t) + _SKY_BOTTOM * t).astype(np.uint8)
        bg = np.empty((self.height, self.width, 3), np.uint8)
        bg[: self.ground_row] = sky[:, None, :]
        bg[self.ground_row :] = _GROUND
        bg[self.ground_row : self.ground_row + 2] = _GROUND_LINE
        self._background = bg

    # --------------------------------------------------------------------- primitives --
    @staticmethod
    def _rect(img: np.ndarray, r0: float, c0: float, r1: float, c1: float, color) -> None:
        h, w = img.shape[:2]
        a, b = max(int(round(min(r0, r1))), 0), min(int(round(max(r0, r1))), h)
        c, d = max(int(round(min(c0, c1))), 0), min(int(round(max(c0, c1))), w)
        if a < b and c < d:
            img[a:b, c:d] = color

    @staticmethod
    def _disc(img: np.ndarray, r: float, c: float, radius: float, color) -> None:
        h, w = img.shape[:2]
        a, b = max(int(r - radius - 1), 0), min(int(r + radius + 2), h)
        c0, c1 = max(int(c - radius - 1), 0), min(int(c + radius + 2), w)
        if a >= b or c0 >= c1:
            return
        rr = np.arange(a, b, dtype=np.float32)[:, None] + 0.5 - r
        cc = np.arange(c0, c1, dtype=np.float32)[None, :] + 0.5 - c
        mask = rr * rr + cc * cc <= radius * radius
        img[a:b, c0:c1][mask] = color

    @staticmethod
    def _segment(img: np.ndarray, r0: float, c0: float, r1: float, c1: float, width: float,
                 color) -> None:
        h, w = img.shape[:2]
        half = 0.5 * width
        a = max(int(min(r0, r1) - half - 1), 0)
        b = min(int(max(r0, r1) + half + 2), h)
        c = max(int(min(c0, c1) - half - 1), 0)
        d = min(int(max(c0, c1) + half + 2), w)
        if a >= b or c >= d:
            return
        rr = np.arange(a, b, dtype=np.float32)[:, None] + 0.5
        cc = np.arange(c, d, dtype=np.float32)[None, :] + 0.5
        dr, dc = r1 - r0, c1 - c0
        length2 = dr * dr + dc * dc
        if length2 <= 1e-12:
            t = np.zeros_like(rr * cc)
        else:
            t = np.clip(((rr - r0) * dr + (cc - c0) * dc) / length2, 0.0, 1.0)
        er = rr - (r0 + t * dr)
        ec = cc - (c0 + t * dc)
        mask = er * er + ec * ec <= half * half
        img[a:b, c:d][mask] = color

    # -------------------------------------------------------------------------- frame --
    def draw(
        self,
        params: LanderParams,
        y: float,
        phi: float,
        *,
        ground_force: float,
        peak_ground_force: float,
        damping_fraction: float,
        ratchet: bool,
        time_fraction: float,
        view_height_m: float,
    ) -> np.ndarray:
        """One frame (a new uint8 array) of the lander at hinge height ``y`` [m], deflection
        ``phi`` [rad], with the ground force [N] and its peak so far, the damping in force as a
        fraction of its range, the ratchet state and the elapsed fraction of the episode."""
        img = self._background.copy()
        usable = self.ground_row - 12
        scale = usable / max(view_height_m, 1e-3)  # pixels per metre
        centre = 0.44 * self.width
        ground = self.ground_row

        def px(x_m: float, y_m: float) -> tuple[float, float]:
            return ground - y_m * scale, centre + x_m * scale

        s = params.leg_length_m
        theta = params.rest_angle_rad + phi
        hx = _HINGE_HALF_SPAN_M
        foot_dx = s * math.cos(theta)
        foot_dy = s * math.sin(theta)
        leg_w = max(2.0, 0.012 * scale)
        drum_r = max(3.0, 0.018 * scale)
        ratio = params.leg_pulley_radius_m / params.spring_pulley_radius_m
        spoke = phi * min(ratio, 4.0)  # the drum turns with the leg (slowed down to be seen)
        shade = float(np.clip(damping_fraction, 0.0, 1.0))
        drum_col = np.array([60 + 40 * shade, 90 + 60 * shade, 140 + 115 * shade], np.uint8)
        for side in (-1.0, 1.0):
            hr, hc = px(side * hx, y)
            fr, fc = px(side * (hx + foot_dx), y + foot_dy)
            self._segment(img, hr, hc, fr, fc, leg_w, _LEG)
            self._disc(img, fr, fc, 0.6 * leg_w + 1.0, _FOOT)
        # chassis: a box whose bottom edge carries the hinges, with the payload on top
        top_r, left_c = px(-hx - 0.02, y + 0.06)
        bot_r, right_c = px(hx + 0.02, y + 0.005)
        self._rect(img, top_r, left_c, bot_r, right_c, _CHASSIS)
        pr0, pc0 = px(-0.025, y + 0.09)
        pr1, pc1 = px(0.025, y + 0.06)
        self._rect(img, pr0, pc0, pr1, pc1, _PAYLOAD)
        for side in (-1.0, 1.0):
            hr, hc = px(side * hx, y)
            self._disc(img, hr, hc, drum_r, drum_col)
            ang = side * spoke
            self._segment(img, hr, hc, hr - drum_r * math.sin(ang), hc + side * drum_r *
                          math.cos(ang), max(1.5, 0.3 * drum_r), _LEG)
            if ratchet:
                self._disc(img, hr - drum_r, hc, max(2.0, 0.35 * drum_r), _PAWL)
        # the ground force gauge
        c0, c1 = self.gauge_col, self.gauge_col + 18
        g_top, g_bot = 14, ground - 6
        self._rect(img, g_top, c0, g_bot, c1, _GAUGE_BG)
        ref = params.chassis_mass_per_leg_kg * (
            params.best_possible_deceleration_m_s2 + params.gravity_m_s2
        )
        span = g_bot - g_top

        def level(force: float) -> float:
            frac = min(max(force / (ref * _GAUGE_FULL_SCALE), 0.0), 1.0) if ref > 0 else 0.0
            return g_bot - frac * span

        col = _GAUGE_OK if ground_force <= ref * 1.05 else _GAUGE_HIGH
        self._rect(img, level(ground_force), c0 + 3, g_bot, c1 - 3, col)
        tick = level(ref)
        self._rect(img, tick - 1, c0 - 4, tick + 1, c1 + 4, _TICK)
        peak = level(peak_ground_force)
        self._rect(img, peak - 1, c0, peak + 1, c1, _PEAK)
        # elapsed time
        tf = min(max(time_fraction, 0.0), 1.0)
        self._rect(img, 3, 6, 7, 6 + tf * (self.gauge_col - 18), _TIME)
        return img


class HumanViewer:
    """A window that shows frames at up to ``fps`` frames per second (pygame or matplotlib)."""

    def __init__(self, title: str = "VRD lander", fps: float = 50.0):
        self.title = title
        self.fps = float(fps)
        self._backend: str | None = None
        self._screen: Any = None
        self._clock: Any = None
        self._fig: Any = None
        self._im: Any = None
        self._warned = False

    def show(self, frame: np.ndarray) -> None:
        if self._backend is None:
            self._open(frame)
        if self._backend == "pygame":
            import pygame  # noqa: PLC0415 (optional: the window's backend)

            pygame.event.pump()
            surf = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
            self._screen.blit(surf, (0, 0))
            pygame.display.flip()
            self._clock.tick(self.fps)
        elif self._backend == "matplotlib":
            import matplotlib.pyplot as plt  # noqa: PLC0415 (optional: the window's backend)

            self._im.set_data(frame)
            self._fig.canvas.draw_idle()
            plt.pause(1.0 / self.fps)

    def _open(self, frame: np.ndarray) -> None:
        if not display_available():
            self._backend = "none"
            logger.warn(
                "render_mode='human' needs a display and pygame or an interactive matplotlib "
                "backend, and they were not found; frames are not shown (render_mode="
                "'rgb_array' returns them as arrays)"
            )
            return
        try:
            if _window_backend() != "pygame":
                raise ImportError
            import pygame  # noqa: PLC0415 (optional: the window's backend)

            pygame.display.init()
            self._screen = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            pygame.display.set_caption(self.title)
            self._clock = pygame.time.Clock()
            self._backend = "pygame"
            return
        except (ImportError, RuntimeError):  # no pygame, or no window (pygame.error): matplotlib
            pass  # noqa: S110 (falls through to the next backend)
        try:
            import matplotlib.pyplot as plt  # noqa: PLC0415 (optional: the window's backend)

            plt.ion()
            self._fig, ax = plt.subplots(num=self.title)
            ax.set_axis_off()
            self._im = ax.imshow(frame)
            self._backend = "matplotlib"
        except Exception as exc:  # noqa: BLE001 (each GUI toolkit raises its own errors)
            self._backend = "none"
            logger.warn(f"render_mode='human' could not open a window ({exc}); frames not shown")

    def close(self) -> None:
        if self._backend == "pygame":
            import pygame  # noqa: PLC0415 (optional: the window's backend)

            pygame.display.quit()
        elif self._backend == "matplotlib":
            import matplotlib.pyplot as plt  # noqa: PLC0415 (optional: the window's backend)

            plt.close(self._fig)
        self._backend = None
        self._screen = self._clock = self._fig = self._im = None

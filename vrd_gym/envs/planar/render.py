"""Drawing the planar lander without a display (numpy only).

:class:`PlanarRenderer` draws the side view in the plane of symmetry: the sloping ground, the
chassis (its rim and faces, turned by the pitch), leg 1 and legs 2-3 (one strut: the two lie on
each other in projection) with their hinges (the hinge's colour is the commanded damping in
force, a red pawl shows the ratchet engaged), the normal ground force at each foot as an arrow,
and a text line with the time since the first contact, the peak deceleration so far and the
pitch. The camera follows the lander along the slope. Frames are ``(height, width, 3)`` uint8.
"""

from __future__ import annotations

import math

import numpy as np

from ...physics import planar_kernel as PK
from ..render import LanderRenderer
from . import _step as S

__all__ = ["PlanarRenderer", "frame_of"]

_SKY = np.array([28, 34, 64], np.uint8)
_GROUND = np.array([120, 96, 72], np.uint8)
_CHASSIS = np.array([210, 210, 220], np.uint8)
_LEG1 = np.array([235, 235, 235], np.uint8)
_LEG23 = np.array([170, 180, 200], np.uint8)
_FOOT = np.array([60, 60, 60], np.uint8)
_PAWL = np.array([230, 40, 40], np.uint8)
_FORCE = np.array([255, 220, 0], np.uint8)
_TEXT = np.array([255, 255, 255], np.uint8)
_CALM = np.array([80, 120, 220], np.float32)
_STIFF = np.array([240, 120, 40], np.float32)

#: Pixels per metre, and metres of arrow per newton of ground force.
_SCALE_PX_PER_M = 700.0
_ARROW_M_PER_N = 0.004

# a 3 x 5 bitmap font of the characters the text line uses (rows top to bottom, 3 bits each)
_FONT: dict[str, tuple[int, ...]] = {
    "0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7), "3": (7, 1, 7, 1, 7),
    "4": (5, 5, 7, 1, 1), "5": (7, 4, 7, 1, 7), "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 2, 2),
    "8": (7, 5, 7, 5, 7), "9": (7, 5, 7, 1, 7), ".": (0, 0, 0, 0, 2), "-": (0, 0, 7, 0, 0),
    " ": (0, 0, 0, 0, 0), "=": (0, 7, 0, 7, 0), "/": (1, 1, 2, 4, 4), "t": (2, 7, 2, 2, 3),
    "s": (3, 4, 2, 1, 6), "p": (7, 5, 7, 4, 4), "e": (7, 4, 7, 4, 7), "a": (2, 5, 7, 5, 5),
    "k": (5, 6, 4, 6, 5), "m": (5, 7, 7, 5, 5), "i": (2, 0, 2, 2, 2), "c": (7, 4, 4, 4, 7),
    "h": (4, 4, 7, 5, 5), "d": (1, 1, 7, 5, 7), "g": (7, 5, 7, 1, 7),
}


class PlanarRenderer:
    """A numpy rasteriser of the planar lander; one per environment (it keeps its canvas)."""

    def __init__(self, width: int = 480, height: int = 360):
        if width < 64 or height < 64:
            raise ValueError(f"the frame must be at least 64 x 64 pixels; got {width} x {height}")
        self.width = int(width)
        self.height = int(height)
        rows = np.arange(self.height, dtype=np.float32)[:, None] + 0.5
        cols = np.arange(self.width, dtype=np.float32)[None, :] + 0.5
        self._rows, self._cols = rows, cols

    def _polygon(self, img: np.ndarray, pts: list[tuple[float, float]], color) -> None:
        """Fill the convex polygon ``pts`` (pixel (row, col), in order)."""
        r = np.array([p[0] for p in pts])
        c = np.array([p[1] for p in pts])
        a, b = max(int(r.min()) - 1, 0), min(int(r.max()) + 2, self.height)
        c0, c1 = max(int(c.min()) - 1, 0), min(int(c.max()) + 2, self.width)
        if a >= b or c0 >= c1:
            return
        rr = self._rows[a:b]
        cc = self._cols[:, c0:c1]
        inside = np.ones((b - a, c1 - c0), dtype=bool)
        pos = np.ones_like(inside)
        for k in range(len(pts)):
            r0, q0 = pts[k]
            r1, q1 = pts[(k + 1) % len(pts)]
            cross = (r1 - r0) * (cc - q0) - (q1 - q0) * (rr - r0)
            inside &= cross >= 0
            pos &= cross <= 0
        img[a:b, c0:c1][inside | pos] = color

    def _text(self, img: np.ndarray, text: str, row: int, col: int, size: int = 2) -> None:
        for ch in text:
            glyph = _FONT.get(ch, _FONT[" "])
            for k, bits in enumerate(glyph):
                for j in range(3):
                    if bits & (4 >> j):
                        r = row + k * size
                        c = col + j * size
                        img[r:r + size, c:c + size] = _TEXT
            col += 4 * size

    def draw(self, *, x: float, y: float, pitch: float, theta1: float, theta23: float,
             slope: float, hinge_radius: float, leg_length: float, chassis_radius: float,
             chassis_bottom: float, chassis_top: float, force1: float, force23: float,
             damping1: float, damping23: float, ratchet1: bool, ratchet23: bool, time_s: float,
             peak_deceleration: float) -> np.ndarray:
        """One frame. Positions [m] and angles [rad] as the kernel's state has them; forces
        [N]; damping fractions in [0, 1] of the command range."""
        w, h = self.width, self.height
        k = _SCALE_PX_PER_M
        ta = math.tan(slope)
        # the camera: the lander's hinge centre a third of the way down the frame
        cx, cy = x, y - 0.12

        def px(xm: float, ym: float) -> tuple[float, float]:
            return (h / 2 - (ym - cy) * k, w / 2 + (xm - cx) * k)

        img = np.empty((h, w, 3), np.uint8)
        img[:] = _SKY
        # the ground: below y = -x tan(slope)
        left = cx - w / (2 * k) - 0.1
        right = cx + w / (2 * k) + 0.1
        deep = cy - h / k
        self._polygon(img, [px(left, -left * ta), px(right, -right * ta), px(right, deep),
                            px(left, deep)], _GROUND)
        cp, sp = math.cos(pitch), math.sin(pitch)

        def body(u: float, v: float) -> tuple[float, float]:
            return px(x + u * cp - v * sp, y + u * sp + v * cp)

        rc = chassis_radius
        self._polygon(img, [body(-rc, chassis_bottom), body(rc, chassis_bottom),
                            body(rc, chassis_top), body(-rc, chassis_top)], _CHASSIS)
        # legs: 1 at (rh, 0) in the body frame, 2-3 in projection at (-rh/2, 0)
        legs = ((hinge_radius, 1.0, theta1, _LEG1, damping1, ratchet1, force1),
                (-0.5 * hinge_radius, -0.5, theta23, _LEG23, damping23, ratchet23, force23))
        for hinge_u, sign, theta, colour, damping, ratchet, force in legs:
            foot_u = hinge_u + sign * leg_length * math.cos(theta)
            foot_v = leg_length * math.sin(theta)
            r0, c0 = body(hinge_u, 0.0)
            r1, c1 = body(foot_u, foot_v)
            LanderRenderer._segment(img, r0, c0, r1, c1, 4.0, colour)
            LanderRenderer._disc(img, r1, c1, 4.0, _FOOT)
            frac = min(max(damping, 0.0), 1.0)
            hub = (_CALM * (1 - frac) + _STIFF * frac).astype(np.uint8)
            LanderRenderer._disc(img, r0, c0, 6.0, hub)
            if ratchet:
                LanderRenderer._disc(img, r0, c0, 2.5, _PAWL)
            if force > 0.0:  # the normal ground force, from the foot along the normal
                length = force * _ARROW_M_PER_N * k
                LanderRenderer._segment(img, r1, c1, r1 - length * math.cos(slope),
                                        c1 + length * math.sin(slope), 3.0, _FORCE)
        peak = peak_deceleration if math.isfinite(peak_deceleration) else 0.0
        self._text(img, f"t={time_s:.3f} s  peak={peak:.1f} m/s2  pitch={math.degrees(pitch):.1f}"
                   " deg", 6, 6)
        return img


def frame_of(renderer: PlanarRenderer, core, i: int) -> np.ndarray:
    """Lander ``i`` of a :class:`~vrd_gym.envs.planar.core.PlanarCore` drawn by ``renderer``."""
    b = core.batch
    st = b.state[i]
    acc = b.acc[i]
    f = core.f[i]
    p = b.params[i]
    th0 = p.leg.rest_angle_rad
    span = f[S.PlanarRow.CMAX] - f[S.PlanarRow.CMIN]
    return renderer.draw(
        x=float(st[PK.STATE.X]), y=float(st[PK.STATE.Y]), pitch=float(st[PK.STATE.PITCH]),
        theta1=th0 + float(st[PK.STATE.PHI1]), theta23=th0 + float(st[PK.STATE.PHI23]),
        slope=p.slope_rad, hinge_radius=p.hinge_radius_m, leg_length=p.leg.leg_length_m,
        chassis_radius=p.chassis_radius_m, chassis_bottom=p.chassis_bottom_m,
        chassis_top=p.chassis_top_m, force1=max(float(acc[PK.ACC.FN1]), 0.0),
        force23=max(float(acc[PK.ACC.FN23]), 0.0),
        damping1=float((f[S.PlanarRow.C1_NOW] - f[S.PlanarRow.CMIN]) / span),
        damping23=float((f[S.PlanarRow.C23_NOW] - f[S.PlanarRow.CMIN]) / span),
        ratchet1=bool(f[S.PlanarRow.R1_NOW]), ratchet23=bool(f[S.PlanarRow.R23_NOW]),
        time_s=float(acc[PK.ACC.T]), peak_deceleration=float(acc[PK.ACC.PEAK_DEC]))

"""Policies of the planar (3 d.o.f.) three-legged lander, ``vrd_gym/VRDPlanarLander-v0``.

The semi-active controllers written from the
physics (:class:`PlanarConstantForce`, :class:`PlanarLevelling`): the bar the learned agents
and the planar oracle (:mod:`vrd_gym.policies.oracle.planar`) are measured against.

The controllers read only the environment's observation (an IMU, pitch, an altimeter, each
leg's deflection, rate, foot contact, ratchet state and damping in force, time since the first
contact; decoded by name through :func:`~vrd_gym.envs.planar.planar_observation_layout`), and
command the four actions of the environment: the damping of leg 1, its ratchet, the damping of
legs 2-3 (one command for both: they move together in this model), their ratchet. What a
controller knows of its lander is a design, a :class:`~vrd_gym.params.LanderParams` (the leg:
Table 2 by default): the leg geometry, the drum's design foot force, the passive hinge damping,
the chassis mass and the gravity it was built for. The episode's own parameters (slope, soil,
gravity, touchdown attitude) are not given to it, as they are not given to a trained agent.

Symbols (per leg ``j``: 1, or 2-3): ``s`` leg length, ``theta_j = theta_0 + varphi_j`` the leg
angle to the chassis' hinge plane (negative: below it), ``varphi_j'`` its deflection rate,
``L_j = s cos(theta_j)`` the lever arm of a foot force normal to the hinge plane, ``Y`` the
available stroke, ``m/3`` the chassis mass a leg carries, ``F_d`` the drum's design foot force,
``c_p`` the passive hinge damping, ``psi'`` the gyro's pitch rate (> 0 lifts leg 1). With the
foot at rest on the ground, the hinge approaches the ground at ``v_j = varphi_j' L_j`` and has
travelled ``Y_j = s (sin theta_j - sin theta_0)`` since the leg's touchdown.

The names (``planar-constant-force``, ``planar-levelling``; the passive designs
``planar-passive-*`` are :class:`~vrd_gym.policies.passive.PlanarPassiveBaseline`) are
registered in :mod:`vrd_gym.policies.registry` with ``env_id="vrd_gym/VRDPlanarLander-v0"``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from ..envs._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT
from ..envs.observation import ObservationLayout
from ..envs.planar import planar_observation_layout
from ..params import LanderParams
from .base import Policy
from .heuristics import LegController

__all__ = [
    "PlanarConstantForce",
    "PlanarConstantForceLocked",
    "PlanarHeuristic",
    "PlanarLevelling",
]

#: Below this hinge speed [m/s] the damping laws stop dividing by it.
_V_EPS = 1e-2
#: A leg counts as having compressed (its inversion may latch its ratchet) past this fraction of
#: its stroke angle: above the encoder's noise (1 % of the stroke by default).
_MIN_DEFLECTION_FRACTION = 0.05


class PlanarHeuristic(LegController, Policy):
    """The common part of the planar controllers: the decoded measurements per leg, the command
    map, the per-leg ratchet latch at the leg's inversion point.

    Args:
        params: the leg design the controller is written for (Table 2 by default).
        c_min, c_max: the environment's commanded damping range [N m s/rad].
        ctrl_dt: the environment's control interval [s].
        name, description: instead of the class's (a registered variant's).

    A leg's ratchet latches (engaged for the rest of the episode) at the leg's inversion
    point: its foot on the ground, deflected past 5 % of its stroke angle, and its deflection
    rate no longer positive. Latched, the leg can still compress but not extend, so the energy
    its drum stored is not given back to the chassis (the paper's one-way mechanism); its
    damper then opens (``c_min``).
    """

    kind = "heuristic"

    def __init__(self, params: LanderParams | None = None, *, c_min: float = DEFAULT_C_MIN,
                 c_max: float = DEFAULT_C_MAX, ctrl_dt: float = DEFAULT_CTRL_DT,
                 name: str | None = None, description: str | None = None):
        p = params if params is not None else LanderParams()
        if not isinstance(p, LanderParams):
            raise ValueError(f"params = {params!r} must be a LanderParams (the leg design)")
        self._set_leg(p, c_min, c_max, ctrl_dt, name, description)
        self._layout: ObservationLayout | None = None
        self.reset(1)

    @property
    def observation_layout(self) -> ObservationLayout:
        """The sensor channels read (privileged channels, if appended, are not read)."""
        if self._layout is None or \
                self._layout.channel("leg1_damping_Nms_per_rad").scale != self.c_max:
            self._layout = planar_observation_layout(self.c_max)
        return self._layout

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        return MappingProxyType({"spring": "vrd", "action_mode": "damping+ratchet",
                                 "c_min": self.c_min, "c_max": self.c_max,
                                 "ctrl_dt": self.ctrl_dt})

    def reset(self, n: int = 1) -> None:
        self.n = int(n)
        self.step_count = 0
        self.latched = np.zeros((self.n, 2), dtype=np.bool_)  # leg 1, legs 2-3
        self.compressed = np.zeros((self.n, 2), dtype=np.bool_)
        self.prev_pitch_rate = np.zeros(self.n)

    def _rows(self, rows: np.ndarray | list[int]) -> np.ndarray:
        idx = np.asarray(rows, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n):
            raise ValueError(f"rows = {rows!r} must index the {self.n} episodes of the batch")
        return idx

    def reset_rows(self, rows: np.ndarray | list[int]) -> None:
        """Start a new episode in the given rows only (the others go on): a vector environment
        that resets its sub-environments one by one (training a residual) keeps one
        controller."""
        idx = self._rows(rows)
        self.latched[idx] = False
        self.compressed[idx] = False
        self.prev_pitch_rate[idx] = 0.0

    def damping_to_action(self, c_cmd: np.ndarray) -> np.ndarray:
        """The action component of a commanded damping [N m s/rad] (clipped to the range)."""
        c = np.clip(c_cmd, self.c_min, self.c_max)
        return 2.0 * (c - self.c_min) / (self.c_max - self.c_min) - 1.0

    def measure(self, o: np.ndarray) -> dict[str, np.ndarray]:
        """The decoded measurements; per-leg arrays ``(n, 2)`` (leg 1, legs 2-3)."""
        layout = self.observation_layout
        v = layout.decode(o[:, : layout.dim])
        phi = np.stack([v["leg1_deflection_fraction"], v["legs23_deflection_fraction"]],
                       axis=1) * self.stroke_angle
        rate = np.stack([v["leg1_rate_rad_s"], v["legs23_rate_rad_s"]], axis=1)
        contact = np.stack([v["leg1_contact"], v["legs23_contact"]], axis=1) > 0.5
        theta = self.theta0 + phi
        lever = self.leg_length * np.cos(theta)
        travelled = np.maximum(self.leg_length * (np.sin(theta) - math.sin(self.theta0)), 0.0)
        return {"phi": phi, "rate": rate, "contact": contact, "theta": theta, "lever": lever,
                "speed": np.maximum(rate, 0.0) * lever, "travelled": travelled,
                "pitch": v["pitch_rad"], "pitch_rate": v["pitch_rate_rad_s"]}

    def act(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        single = o.ndim == 1
        o = o.reshape(1, -1) if single else o
        if o.shape[0] != self.n:
            self.reset(o.shape[0])
        m = self.measure(o)
        self.compressed |= m["contact"] & (m["phi"] > _MIN_DEFLECTION_FRACTION
                                           * self.stroke_angle)
        c_total = self.damping(m)  # (n, 2), passive part included
        ratchet = self.ratchet(m)
        c_total = np.where(ratchet, self.c_passive + self.c_min, c_total)
        self.prev_pitch_rate = m["pitch_rate"].copy()
        self.step_count += 1
        a = np.empty((o.shape[0], 4))
        a[:, 0] = self.damping_to_action(c_total[:, 0] - self.c_passive)
        a[:, 2] = self.damping_to_action(c_total[:, 1] - self.c_passive)
        a[:, 1] = np.where(ratchet[:, 0], 1.0, -1.0)
        a[:, 3] = np.where(ratchet[:, 1], 1.0, -1.0)
        return a[0] if single else a

    def inversion(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """Per leg: has it passed its inversion point (latched from then on)?"""
        self.latched |= self.compressed & m["contact"] & (m["rate"] <= 0.0)
        return self.latched.copy()

    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """The hinge damping in force wanted per leg [N m s/rad] (passive part included)."""
        return np.full((self.n, 2), self.c_passive + self.c_min)

    def ratchet(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """Per leg: is its ratchet commanded engaged this step?"""
        return self.inversion(m)


class PlanarConstantForce(PlanarHeuristic):
    """The first environment's constant-force law and ratchet, applied to each leg.

    Each leg, from its foot's touchdown on, asks for the constant foot force that stops the
    chassis mass it carries (``m/3``) within what is left of a fraction ``f`` of its stroke:
    ``a_j = v_j^2 / (2 (f Y - Y_j))`` (Eq 30 with the stroke left), a foot force
    ``F_j = (m/3)(g + a_j)``, of which the drum gives ``F_d`` and the damper the rest, a torque
    ``(F_j - F_d) L_j`` at the rate ``varphi_j'``::

        c_j = (F_j - F_d) L_j / varphi_j'         (varphi_j' > 0, foot on the ground)
        c_j = c_min + c_p                         (otherwise)
        c_cmd,j = clip(c_j - c_p, c_min, c_max)
        ratchet_j = engaged from leg j's inversion point on (latched; see PlanarHeuristic)

    Re-planned every step on what is left, as in the first environment. ``g`` and ``m`` are the
    design's (Table 2: Earth, 2.7 kg): the law does not know the body it lands on.

    Args:
        stroke_fraction: ``f`` in (0, 1] (0.9 in the first environment; tuned here, see
            ``experiments/tune_planar_heuristics.py``).
        other arguments: see :class:`PlanarHeuristic`.
    """

    name = "planar-constant-force"
    description = "per leg: damping for the constant foot force that stops in the stroke, " \
                  "then ratchet"

    def __init__(self, params: LanderParams | None = None, *, stroke_fraction: float = 0.9,
                 **kwargs: Any):
        if not (isinstance(stroke_fraction, (int, float)) and 0.0 < stroke_fraction <= 1.0):
            raise ValueError(f"stroke_fraction = {stroke_fraction!r} must be in (0, 1]")
        super().__init__(params, **kwargs)
        self.stroke_fraction = float(stroke_fraction)
        self.mass_per_leg = self.params.chassis_mass_per_leg_kg
        self.gravity = self.params.gravity_m_s2
        self.drum_force = self.params.design_foot_force_N

    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        v = m["speed"]
        left = np.maximum(self.stroke_fraction * self.stroke - m["travelled"], 1e-3)
        force = self.mass_per_leg * (self.gravity + v * v / (2.0 * left))
        rate = np.maximum(m["rate"], _V_EPS / np.maximum(m["lever"], 1e-6))
        c = (force - self.drum_force) * m["lever"] / rate
        active = m["contact"] & (m["rate"] > 0.0)
        return np.where(active, np.maximum(c, self.c_passive + self.c_min),
                        self.c_passive + self.c_min)


class PlanarConstantForceLocked(PlanarConstantForce):
    """The per-leg constant-force law with both ratchets engaged from the touchdown on.

    The damping is :class:`PlanarConstantForce`'s (a leg whose ratchet is engaged still
    compresses, and its damper still shapes the stroke; it opens at the leg's inversion point,
    as there); the ratchets are engaged from the first step, so no leg extends once its foot has
    pushed it in: the drum's stored energy is never given back, not even during the stroke's
    oscillations, and the uphill or the first-struck side cannot push the chassis into a turn.
    The planar oracle's schedules engage the ratchets from the touchdown on most landings of
    ``slopes`` and ``lunar``, which is where this law comes from (docs/planar_env.md).

    Args: see :class:`PlanarConstantForce` (``stroke_fraction`` is that law's tuned gain).
    """

    name = "planar-constant-force-locked"
    description = "per leg: damping for the constant foot force that stops in the stroke; " \
                  "both ratchets engaged from touchdown"

    def act(self, obs: np.ndarray) -> np.ndarray:
        a = super().act(obs)
        a[..., 1] = 1.0
        a[..., 3] = 1.0
        return a


class PlanarLevelling(PlanarConstantForce):
    """Attitude-aware: the per-leg constant-force law, with the damping shifted between the legs
    against the chassis' rotation (the gyro), and both ratchets locked when the rotation turns.

    A landing on a slope, or with pitch or horizontal velocity, loads one side first: the chassis
    rotates towards that side, and a lander tips over when that rotation carries its centre of
    mass beyond the downhill foot. The law stiffens the leg on the side going down and softens
    the other, a pitch-rate feedback on the force allocation (``psi' > 0``: leg 1 rises, legs
    2-3's side goes down)::

        dc = k_rate psi'                                 [N m s/rad]
        c_1  = c_1,cf  - dc,    c_23 = c_23,cf + dc      (each clipped to the range)
        ratchets: leg j's at its inversion point; both, once the pitch rate has changed sign
                  after the first foot compressed (the rotation turns: the legs' springs would
                  now push it the other way) when ``lock_on_turn``

    where ``c_j,cf`` is :class:`PlanarConstantForce`'s damping (``c_min + c_p`` on a leg that
    is not compressing). A pitch rate below ``rate_deadband`` [rad/s] (three times the gyro's
    default noise) counts as zero.

    Args:
        k_rate: ``k_rate`` [N m s/rad per rad/s]; negative softens the side going down
            instead (the leg that strikes first gives way). The registered
            ``planar-levelling`` has ``k_rate=0``: on the training seeds of ``flat`` and
            ``slopes`` (``experiments/tune_planar_heuristics.py``) no shift beat none, and the
            lock on the turn is what the gyro adds.
        lock_on_turn: lock both ratchets when the rotation turns.
        rate_deadband: see above [rad/s].
        stroke_fraction, other arguments: see :class:`PlanarConstantForce`.
    """

    name = "planar-levelling"
    description = "per-leg constant force shifted against the pitch rate (gyro), ratchets " \
                  "locked when the rotation turns"

    def __init__(self, params: LanderParams | None = None, *, k_rate: float = 0.0,
                 lock_on_turn: bool = True, rate_deadband: float = 0.15, **kwargs: Any):
        if not (isinstance(k_rate, (int, float)) and math.isfinite(k_rate)):
            raise ValueError(f"k_rate = {k_rate!r} must be a finite number [N m s/rad per "
                             "rad/s]")
        if not (isinstance(rate_deadband, (int, float)) and rate_deadband >= 0.0):
            raise ValueError(f"rate_deadband = {rate_deadband!r} must be >= 0 [rad/s]")
        super().__init__(params, **kwargs)
        self.k_rate = float(k_rate)
        self.lock_on_turn = bool(lock_on_turn)
        self.rate_deadband = float(rate_deadband)

    def reset(self, n: int = 1) -> None:
        super().reset(n)
        self.rate_sign = np.zeros(self.n)  # the rotation's sign since the first compression
        self.turned = np.zeros(self.n, dtype=np.bool_)

    def reset_rows(self, rows: np.ndarray | list[int]) -> None:
        super().reset_rows(rows)
        idx = self._rows(rows)
        self.rate_sign[idx] = 0.0
        self.turned[idx] = False

    def _rate(self, m: dict[str, np.ndarray]) -> np.ndarray:
        r = m["pitch_rate"]
        return np.where(np.abs(r) > self.rate_deadband, r, 0.0)

    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        c = super().damping(m)
        dc = self.k_rate * self._rate(m)
        out = c + np.stack([-dc, dc], axis=1)
        return np.clip(out, self.c_passive + self.c_min, self.c_passive + self.c_max)

    def ratchet(self, m: dict[str, np.ndarray]) -> np.ndarray:
        legs = self.inversion(m)
        if not self.lock_on_turn:
            return legs
        sign = np.sign(self._rate(m))
        started = self.compressed.any(axis=1)
        first = started & (self.rate_sign == 0.0) & (sign != 0.0)
        self.rate_sign = np.where(first, sign, self.rate_sign)
        self.turned |= started & (self.rate_sign != 0.0) & (sign == -self.rate_sign)
        return legs | self.turned[:, None]

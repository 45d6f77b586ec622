"""Semi-active controllers written from the physics: the bar the learned agents must clear.

Each controller is a :class:`~vrd_gym.policies.Policy` that reads only the environment's
observation (what a real lander measures: chassis height and velocity, the payload
accelerometer, the leg deflection and its rate, see ``VRDLanderEnv``; decoded by name through
the environment's :class:`~vrd_gym.envs.ObservationLayout`) and commands the hinge
damper and the ratchet of ``vrd_gym/VRDLander-v0`` (the VRD spring, ``action_mode=
"damping+ratchet"``). What a controller knows of its lander is a design, a
:class:`~vrd_gym.params.LanderParams` (Table 2 by default): the leg geometry, the drum's
design foot force, the passive hinge damping, the chassis mass it was built for. The episode's
own parameters (the mass, gravity and ground drawn from a domain) are not given to it, as they
are not given to a trained agent; gravity is measured (below).

Symbols: ``s`` leg length, ``theta = theta_0 + varphi`` the leg angle to the horizontal
(negative: below it), ``s cos(theta)`` the lever arm of a vertical foot force about the hinge,
``y'`` the chassis' vertical velocity (up > 0), ``varphi'`` the leg's deflection rate, ``Y`` the
available stroke (the chassis travel over the full leg stroke), ``m/3`` the chassis mass one
leg carries, ``F_d`` the drum's quasi-static foot force (``design_foot_force_N``: the VRD is
synthesised to hold it constant over the stroke), ``c`` the hinge damping in force (the passive
``c_p`` plus the commanded ``c_min <= c_cmd <= c_max``).

**Inversion point.** The chassis stops moving down: ``y' >= 0`` (Sec 2's inversion point).
Engaging the ratchet there and keeping it engaged stops the leg from extending, so the energy
the drum stored is not returned to the chassis (the one-way mechanism the paper's Discussion
proposes against the rebound).

**Gravity** is measured, not assumed: the accelerometer reads ``y'' + g`` averaged over the last
control step and the velocity's change over the step gives the same ``y''`` kinematically, so
``g = a_meas - (y'_k - y'_{k-1}) / dt`` from the second step on (exact up to the float32
rounding of the observation).

The names (``ratchet-at-inversion``, ``constant-force``, ``skyhook``, ``skyhook-ratchet`` and
the ``-linear`` ones of the linear-spring leg) are registered in
:mod:`vrd_gym.policies.registry` (the group ``heuristics``); ``make_policy(name)`` builds one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from ..envs import ObservationLayout, lander_observation_layout
from ..envs._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT
from ..params import SPRING_MODELS, LanderParams
from .base import Policy

__all__ = [
    "ConstantForce",
    "HeuristicPolicy",
    "RatchetAtInversion",
    "Skyhook",
]

#: Below this speed [m/s] the damping laws stop dividing by the velocity.
_V_EPS = 1e-2


class LegController:
    """What a heuristic controller knows of the leg: the design ``params`` and what it reads of
    it (``leg_length`` [m], ``theta0`` [rad], ``stroke_angle`` [rad], ``stroke`` [m],
    ``c_passive`` [N m s/rad]), its commanded damping range [N m s/rad] and control interval
    [s]."""

    params: LanderParams
    c_min: float
    c_max: float
    ctrl_dt: float
    leg_length: float
    theta0: float
    stroke_angle: float
    stroke: float
    c_passive: float
    name: str
    description: str

    def _set_leg(self, p: LanderParams, c_min: float, c_max: float, ctrl_dt: float,
                 name: str | None = None, description: str | None = None) -> None:
        """Check the damping range and the control interval (ValueError naming them) and set
        the above (and the policy's ``name`` and ``description`` where given)."""
        if not (math.isfinite(c_min) and math.isfinite(c_max) and c_max > c_min >= 0.0):
            raise ValueError(f"need c_max > c_min >= 0; got c_min = {c_min!r}, c_max = {c_max!r}")
        if not (math.isfinite(ctrl_dt) and ctrl_dt > 0.0):
            raise ValueError(f"ctrl_dt = {ctrl_dt!r} must be a positive number [s]")
        self.params = p
        self.c_min = float(c_min)
        self.c_max = float(c_max)
        self.ctrl_dt = float(ctrl_dt)
        self.leg_length = p.leg_length_m
        self.theta0 = p.rest_angle_rad
        self.stroke_angle = p.stroke_angle_rad
        self.stroke = p.available_stroke_m
        self.c_passive = p.effective_hinge_damping
        if name is not None:
            self.name = name
        if description is not None:
            self.description = description


class HeuristicPolicy(LegController, Policy):
    """The common part: decoding the observation, the command map and the ratchet latch.

    Args:
        params: the lander design the controller is written for (geometry, drum force,
            passive damping, nominal mass); Table 2 by default.
        c_min, c_max: the environment's commanded damping range [N m s/rad].
        ctrl_dt: the environment's control interval [s].
        spring: the spring model of the leg it controls (``vrd`` by default; one of
            :data:`vrd_gym.SPRING_MODELS`); it becomes part of the policy's ``env_overrides``.
        name, description: instead of the class's (a registered variant's).
    """

    kind = "heuristic"

    def __init__(self, params: LanderParams | None = None, *, c_min: float = DEFAULT_C_MIN,
                 c_max: float = DEFAULT_C_MAX, ctrl_dt: float = DEFAULT_CTRL_DT,
                 spring: str = "vrd", name: str | None = None,
                 description: str | None = None):
        if spring not in SPRING_MODELS:
            raise ValueError(f"spring = {spring!r} is not one of {', '.join(SPRING_MODELS)}")
        self.spring = spring
        p = params if params is not None else LanderParams()
        self._set_leg(p, c_min, c_max, ctrl_dt, name, description)
        self._layout: ObservationLayout | None = None
        self.reset(1)

    @property
    def observation_layout(self) -> ObservationLayout:
        """The sensor channels the controller reads (the environment's layout for its
        ``c_max``; privileged channels, if the environment appends them, are not read)."""
        layout = self._layout
        if layout is None or layout.channel("damping_command_Nms_per_rad").scale != self.c_max:
            layout = self._layout = lander_observation_layout(self.c_max)
        return layout

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        return MappingProxyType({"spring": self.spring, "action_mode": "damping+ratchet",
                                 "c_min": self.c_min, "c_max": self.c_max,
                                 "ctrl_dt": self.ctrl_dt})

    # ---------------------------------------------------------------------- state --
    def reset(self, n: int = 1) -> None:
        self.n = int(n)
        self.steps = np.zeros(self.n, dtype=np.int64)  # each row's steps of its episode
        self.latched = np.zeros(self.n, dtype=np.bool_)
        self.v_prev = np.zeros(self.n)
        self.gravity = np.full(self.n, self.params.gravity_m_s2)
        self.y_touchdown = np.zeros(self.n)
        self.v_touchdown = np.zeros(self.n)

    def reset_rows(self, rows: np.ndarray | list[int]) -> None:
        """Start a new episode in the given rows only (the others go on): a vector environment
        that resets its sub-environments one by one (training) keeps one controller."""
        idx = np.asarray(rows, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n):
            raise ValueError(f"rows = {rows!r} must index the {self.n} episodes of the batch")
        self.steps[idx] = 0
        self.latched[idx] = False
        self.v_prev[idx] = 0.0
        self.gravity[idx] = self.params.gravity_m_s2
        self.y_touchdown[idx] = 0.0
        self.v_touchdown[idx] = 0.0

    # ------------------------------------------------------------------------ act --
    def act(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        single = o.ndim == 1
        o = o.reshape(1, -1) if single else o
        if o.shape[0] != self.n:
            self.reset(o.shape[0])
        m = self._measure(o)
        c_total = self.damping(m)
        ratchet = self.ratchet(m)
        self.steps += 1
        a = np.empty((o.shape[0], 2))
        a[:, 0] = self.damping_to_action(c_total - self.c_passive)
        a[:, 1] = np.where(ratchet, 1.0, -1.0)
        return a[0] if single else a

    def _measure(self, o: np.ndarray) -> dict[str, np.ndarray]:
        layout = self.observation_layout
        v = layout.decode(o[:, : layout.dim])
        y = v["height_m"]
        vy = v["velocity_m_s"]
        accel = v["specific_force_m_s2"]
        phi = v["deflection_fraction"] * self.stroke_angle  # the design's full stroke angle
        rate = v["deflection_rate_rad_s"]
        first = self.steps == 0  # an episode's first observation: the touchdown
        self.y_touchdown = np.where(first, y, self.y_touchdown)
        self.v_touchdown = np.where(first, np.maximum(-vy, 0.0), self.v_touchdown)
        self.gravity = np.where(first, self.gravity, accel - (vy - self.v_prev) / self.ctrl_dt)
        self.v_prev = vy.copy()
        theta = self.theta0 + phi
        return {"y": y, "vy": vy, "accel": accel, "phi": phi, "rate": rate, "theta": theta,
                "lever": self.leg_length * np.cos(theta)}

    def damping_to_action(self, c_cmd: np.ndarray) -> np.ndarray:
        """Commanded damping [N m s/rad] -> action component 0 (clipped to the range)."""
        c = np.clip(c_cmd, self.c_min, self.c_max)
        return 2.0 * (c - self.c_min) / (self.c_max - self.c_min) - 1.0

    def ratchet_at_inversion(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """Latched from the first step at which the chassis is no longer moving down."""
        self.latched |= (m["vy"] >= 0.0) & (self.steps > 0)
        return self.latched.copy()

    # ------------------------------------------------------------ the control law --
    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """The hinge damping in force wanted [N m s/rad] (passive part included)."""
        return np.full(self.n, self.c_passive)

    def ratchet(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """Whether the ratchet is engaged this step."""
        return np.zeros(self.n, dtype=np.bool_)


class RatchetAtInversion(HeuristicPolicy):
    """The passive VRD leg plus the ratchet, engaged at the inversion point.

    Control law::

        c_cmd   = c_min                          (the damper stays open: c = c_p)
        ratchet = engaged from the first step with y' >= 0 on (latched)

    The compression is the passive lander's (it bottoms out wherever the passive VRD does);
    the drum's stored energy is kept, so there is almost no rebound.
    """

    name = "ratchet-at-inversion"
    description = "passive VRD damping, ratchet engaged at the inversion point"

    def ratchet(self, m: dict[str, np.ndarray]) -> np.ndarray:
        return self.ratchet_at_inversion(m)


class ConstantForce(HeuristicPolicy):
    """Hold the foot force at the level that stops the lander in the available stroke.

    The lowest constant deceleration that stops a chassis arriving at ``v_0`` within the stroke
    ``Y`` is ``a* = v_0^2 / (2 Y)`` (Eq 30 with the available stroke: the reward's
    normaliser). It needs the vertical foot force ``F* = (m/3) (g + a*)``; the drum supplies
    ``F_d``, so the damper must add ``F* - F_d``, a torque ``(F* - F_d) s cos(theta)`` at the
    leg rate ``varphi' = -y' / (s cos(theta))`` (the foot at rest on the ground)::

        c = (F* - F_d) (s cos(theta))^2 / (-y')          [N m s/rad]

    With Table 4's linear spring (``spring="linear"``, ``constant-force-linear``) the spring's
    foot force is ``k_lin varphi / (s cos(theta))`` (Eq 25) in place of ``F_d``.
        c_cmd = clip(c - c_p, c_min, c_max)
        ratchet = engaged from the inversion point on (latched)

    ``v_0`` is measured at touchdown (the first observation). The law is re-planned every step
    on what is left, ``a*(t) = (-y')^2 / (2 Y_rem)`` with ``Y_rem = f Y - (y_td - y)`` the
    stroke left of a fraction ``f`` of the available one: on its plan this is the same
    constant force; off it (the leg's impact, the ground's compliance, a damper that
    saturates as the lever arm grows over the stroke) it corrects instead of bottoming out.
    ``stroke_fraction`` (``f``, default 0.9) keeps a margin for those.

    The mass is the one parameter of the law the landing draws and the lander does not
    measure: a residual agent may correct it (:meth:`correct`, a factor on ``m`` per row; see
    :mod:`vrd_gym.policies.residual`).

    Args:
        stroke_fraction: ``f`` in (0, 1].
        mass_kg: the chassis mass ``m`` the law assumes (default: the design's); the episode's
            own mass is not observed.
        other arguments: see :class:`HeuristicPolicy`.
    """

    name = "constant-force"
    description = "damping for the constant foot force that stops in the stroke, then ratchet"
    #: The parameters :meth:`correct` takes per row: the logarithm of the factor on ``m``.
    correction_dim = 1

    def __init__(self, params: LanderParams | None = None, *, stroke_fraction: float = 0.9,
                 mass_kg: float | None = None, **kwargs: Any):
        if not 0.0 < stroke_fraction <= 1.0:
            raise ValueError(f"stroke_fraction = {stroke_fraction!r} must be in (0, 1]")
        super().__init__(params, **kwargs)
        if self.spring not in ("vrd", "linear"):
            raise ValueError("the constant-force law needs the VRD's drum force or the linear "
                             f"spring's torque; spring = {self.spring!r} is not one of vrd, linear")
        self.stroke_fraction = float(stroke_fraction)
        self.mass_kg = float(mass_kg) if mass_kg is not None else self.params.lander_mass_kg
        if not self.mass_kg > 0.0:
            raise ValueError(f"mass_kg = {mass_kg!r} must be positive")
        self.drum_force = self.params.design_foot_force_N
        # k_lin of Eq 25 [N m/rad] (0 for the VRD, whose spring force is the drum's F_d)
        self.spring_rate = 0.0
        if self.spring == "linear":
            linear = self.params.replace(spring_model="linear")  # the design's, or Table 4's
            self.spring_rate = linear.spring_torque_parameters()[1]

    def reset(self, n: int = 1) -> None:
        super().reset(n)
        self.mass_factor = np.ones(self.n)  # the correction of the assumed mass, per row

    def reset_rows(self, rows: np.ndarray | list[int]) -> None:
        super().reset_rows(rows)
        self.mass_factor[np.asarray(rows, dtype=np.int64).reshape(-1)] = 1.0

    def correct(self, x: np.ndarray) -> None:
        """From this step on, row ``i`` assumes the mass ``m exp(x[i, 0])`` (``x``: ``(n, 1)``,
        the logarithm of the factor; 0 is the law itself)."""
        x = np.asarray(x, dtype=np.float64).reshape(self.n, self.correction_dim)
        self.mass_factor = np.exp(x[:, 0])

    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        v = np.maximum(-m["vy"], 0.0)
        travelled = self.y_touchdown - m["y"]
        left = np.maximum(self.stroke_fraction * self.stroke - travelled, 1e-3)
        a_req = v * v / (2.0 * left)
        force = (self.mass_kg * self.mass_factor / 3.0) * (self.gravity + a_req)
        c = (force - self.spring_foot_force(m)) * m["lever"] ** 2 / np.maximum(v, _V_EPS)
        # after the inversion point the ratchet holds the leg; the damper stays open
        return np.where(self.latched | (v <= 0.0), self.c_passive, c)

    def spring_foot_force(self, m: dict[str, np.ndarray]) -> np.ndarray:
        """The spring's quasi-static vertical foot force [N]: the drum's ``F_d`` for the VRD;
        ``k_lin varphi / (s cos(theta))`` for the linear spring (Eq 25's torque over the
        lever), which grows over the stroke, so the damper adds less as the leg deflects."""
        if self.spring == "vrd":
            return np.full(self.n, self.drum_force)
        return self.spring_rate * np.maximum(m["phi"], 0.0) / np.maximum(m["lever"], 1e-6)

    def ratchet(self, m: dict[str, np.ndarray]) -> np.ndarray:
        return self.ratchet_at_inversion(m)


class Skyhook(HeuristicPolicy):
    """Clipped continuous skyhook (Karnopp's semi-active suspension law).

    The ideal skyhook damper pushes the chassis against its absolute velocity,
    ``F_sky = -c_sky y'``. The hinge damper can only resist the leg's motion: its torque
    ``c varphi'`` gives the chassis a vertical force ``c varphi' / (s cos(theta))`` upwards
    while the leg compresses (``varphi' > 0``). It can therefore produce ``F_sky`` only when
    the two have the same sign, ``y' varphi' < 0`` (compressing while falling, extending while
    rising)::

        c = c_sky (-y') s cos(theta) / varphi'    if y' varphi' < 0
        c = c_min + c_p                            otherwise
        c_cmd = clip(c - c_p, c_min, c_max)

    With ``ratchet=True`` the ratchet is engaged from the inversion point on as well.

    The gain ``c_sky`` [N s/m] is tuned the usual way, on the design case: the value of a sweep
    of 1-20 N s/m with the best return on the nominal Table 2 drop, 15 N s/m without the
    ratchet (the default) and 2 N s/m with it (``skyhook-ratchet``; the same for the linear
    spring).
    """

    name = "skyhook"
    description = "clipped continuous skyhook damping (gain tuned on the nominal drop)"

    def __init__(self, params: LanderParams | None = None, *, c_sky: float = 15.0,
                 ratchet: bool = False, **kwargs: Any):
        if not c_sky >= 0.0 or not math.isfinite(c_sky):
            raise ValueError(f"c_sky = {c_sky!r} must be a finite number >= 0")
        if ratchet:
            kwargs.setdefault("name", "skyhook-ratchet")
            kwargs.setdefault("description",
                              "clipped continuous skyhook, ratchet engaged at inversion")
        super().__init__(params, **kwargs)
        self.c_sky = float(c_sky)
        self.use_ratchet = bool(ratchet)

    def damping(self, m: dict[str, np.ndarray]) -> np.ndarray:
        vy, rate = m["vy"], m["rate"]
        active = vy * rate < 0.0
        safe = np.where(np.abs(rate) > 1e-6, rate, 1e-6)
        c = self.c_sky * (-vy) * m["lever"] / safe
        return np.where(active, c, self.c_min + self.c_passive)

    def ratchet(self, m: dict[str, np.ndarray]) -> np.ndarray:
        if self.use_ratchet:
            return self.ratchet_at_inversion(m)
        return np.zeros(self.n, dtype=np.bool_)

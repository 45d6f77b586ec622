"""Cross-validation of the hand-derived lander dynamics against MuJoCo.

The one-third lander is rebuilt as a MuJoCo multibody model (MJCF written here): a chassis body
of mass m/3 on a vertical slide joint and a leg body hinged to it, with the leg's mass, mass
position and inertia. MuJoCo computes the kinematics, the mass matrix, gravity and the
centrifugal terms itself; only the constitutive laws are shared with our kernel: every step the
same hinge torque (spring model, end stop, viscous damping) goes in through ``qfrc_applied`` and
the same ground force and Coulomb friction are applied at the foot site with ``mj_applyFT``.
MuJoCo's own contacts and joint springs/dampers are not used, so besides gravity only these
forces act. Both engines integrate with the same small step and are compared on the same grid.

Run ``python -m experiments.crossval_mujoco`` for the table and the overlay plot, ``--json`` for
one JSON object. MuJoCo is an optional extra (``pip install vrd-gym[mujoco]``); it is imported
only when a model is built.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np

from vrd_gym.jsonsafe import json_safe
from vrd_gym.params import SPRING_MODELS, LanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics.metrics import DropMetrics, metrics_from_acc
from vrd_gym.physics.model import TableSet, initial_state, pack
from vrd_gym.simulation import simulate_drop

__all__ = [
    "BOUND_METRIC",
    "BOUND_TRAJECTORY",
    "COMPARED_METRICS",
    "Case",
    "CaseResult",
    "MujocoDrop",
    "MujocoLander",
    "StepForces",
    "check_model",
    "compare_case",
    "default_cases",
    "explicit_convergence",
    "import_mujoco",
    "lander_mjcf",
    "main",
    "overlay_plot",
    "quick_cases",
]

#: Bounds of the issue: max relative trajectory difference, max relative metric difference.
BOUND_TRAJECTORY = 1e-3
BOUND_METRIC = 5e-3

#: Penetrations smaller than this are rounding, not contact [m]. At touchdown the foot is on the
#: ground exactly (the kernel's y + s sin(theta) is 0), but MuJoCo's forward kinematics puts it a
#: few 1e-17 m below, which would switch the ground damper (c v, over 1 N at touchdown) on one
#: step before the kernel does.
CONTACT_ROUNDING_M = 1e-12

#: How the viscous forces enter a step: at the step's end velocity (as our kernel) or its start.
DAMPING_SCHEMES: tuple[str, ...] = ("implicit", "explicit")

#: The paper's metrics (and a few that locate the drop's events) compared between the engines.
COMPARED_METRICS: tuple[str, ...] = (
    "peak_deceleration",
    "peak_deceleration_stroke",
    "Y_d",
    "D",
    "E_d",
    "theoretical_best",
    "eta_E_eff",
    "rebound_height",
    "deceleration_time",
    "max_deflection",
    "peak_ground_force",
)
#: Yes/no outcomes that must agree exactly.
COMPARED_FLAGS: tuple[str, ...] = ("inverted", "bottomed_out", "lifted_off", "crashed")


def import_mujoco() -> ModuleType:
    """Import MuJoCo, or raise ``ImportError`` saying how to install the optional extra."""
    try:
        import mujoco  # noqa: PLC0415 (optional dependency, imported on use)
    except ImportError as exc:
        raise ImportError(
            "the MuJoCo cross-validation needs the 'mujoco' package, an optional extra of "
            "vrd-gym: pip install 'vrd-gym[mujoco]'"
        ) from exc
    return mujoco


# ------------------------------------------------------------------------------ the model --
def lander_mjcf(params: LanderParams, timestep: float) -> str:
    """The MJCF of the one-third lander for ``params``, integrated with ``timestep`` seconds.

    World frame: z up, the chassis rail is the z axis at x = 0 and the leg swings in the x-z
    plane. The chassis body sits at the hinge, so the slide coordinate is the hinge height y.
    The leg frame is the rest pose, its x axis along the leg at theta_0 below the horizontal;
    the hinge axis is -y so that a positive joint angle turns the leg up towards the horizontal,
    i.e. the joint angle *is* varphi (theta = theta_0 + varphi). Gravity is MuJoCo's own.
    """
    mc = params.chassis_mass_per_leg_kg
    ml = params.leg_mass_kg
    a = params.leg_com_distance_m
    iq = params.leg_inertia_about_com_kgm2
    s = params.leg_length_m
    th0 = params.rest_angle_rad
    g = params.gravity_m_s2
    # The chassis only translates, so its rotational inertia never enters; MuJoCo still wants a
    # positive one. The leg only turns about y: I_yy = I_Q is the one that matters.
    chassis_inertia = 1e-9
    return f"""
<mujoco model="vrd-one-third-lander">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{timestep!r}" integrator="Euler" gravity="0 0 {-g!r}">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>
    <body name="chassis" pos="0 0 0">
      <joint name="rail" type="slide" axis="0 0 1" damping="0" armature="0"/>
      <inertial pos="0 0 0" mass="{mc!r}"
                diaginertia="{chassis_inertia!r} {chassis_inertia!r} {chassis_inertia!r}"/>
      <body name="leg" pos="0 0 0" axisangle="0 -1 0 {th0!r}">
        <joint name="hinge" type="hinge" axis="0 -1 0" damping="0" armature="0"/>
        <inertial pos="{a!r} 0 0" mass="{ml!r}" diaginertia="{iq!r} {iq!r} {iq!r}"/>
        <site name="foot" pos="{s!r} 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@dataclass
class MujocoDrop:
    """One MuJoCo drop: the state after every step (index 0: touchdown) and its metrics.

    ``vy``/``vphi`` are MuJoCo's stored velocities, which (started with a half kick, as our
    kernel) are the mid-step velocities; ``acceleration`` is the kinematic y'' over each step.
    """

    params: LanderParams
    dt: float
    time: np.ndarray  # since touchdown [s]
    y: np.ndarray
    vy: np.ndarray
    phi: np.ndarray
    vphi: np.ndarray
    acceleration: np.ndarray  # [0] is 0 (no step yet)
    ground_force: np.ndarray  # applied in each step, [0] is 0
    foot_height: np.ndarray
    metrics: DropMetrics
    wall_s: float = 0.0


class StepForces(NamedTuple):
    """The forces of one step, at its start state (for the metrics and the energy ledger)."""

    fn: float  # ground normal force the step applies [N]
    ft: float  # friction force along x [N]
    stop: float  # end-stop torque [N m]
    over: float  # deflection beyond the full stroke [rad]
    hinge_damper: float  # hinge damper torque c varphi' [N m]
    foot_z: float  # foot height [m]
    jac: tuple[float, float, float, float]  # foot Jacobian (dx/dy, dx/dphi, dz/dy, dz/dphi)
    mass: tuple[float, float, float]  # MuJoCo's M: (M_yy, M_yphi, M_phiphi)


class MujocoLander:
    """The MJCF lander with our force laws applied every step.

    The spring torque M_k is our kernel's constitutive law (``kernel.spring_torque``, the drum
    table included); the end stop, hinge damping, ground spring-damper and Coulomb friction are
    written out here from their definitions. Everything kinematic or inertial (foot position,
    foot Jacobian, mass matrix, gravity, centrifugal force) is MuJoCo's.

    ``damping`` chooses how the viscous forces enter a step (see :meth:`apply_forces`):
    ``"implicit"`` at the step's end velocity as our kernel does, ``"explicit"`` at its start.
    ``ratchet`` engages the ratchet from touchdown on (see :meth:`_ratchet`).
    """

    def __init__(
        self,
        params: LanderParams,
        dt: float,
        ratchet: bool = False,
        damping: str = "implicit",
    ) -> None:
        if damping not in DAMPING_SCHEMES:
            raise ValueError(
                f"damping must be one of {', '.join(DAMPING_SCHEMES)}; got {damping!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt!r} must be a positive step in seconds")
        mj = import_mujoco()
        self._mj = mj
        self.params = params
        self.dt = float(dt)
        self.ratchet = bool(ratchet)
        self.implicit_damping = damping == "implicit"
        self.model = mj.MjModel.from_xml_string(lander_mjcf(params, self.dt))
        self.data = mj.MjData(self.model)
        m = self.model
        if m.nv != 2:
            raise RuntimeError(f"the lander model must have 2 degrees of freedom, has {m.nv}")
        self.foot = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "foot")
        self.leg = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "leg")
        rail = mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, "rail")
        hinge = mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, "hinge")
        self.qy, self.qphi = int(m.jnt_qposadr[rail]), int(m.jnt_qposadr[hinge])
        self.dy, self.dphi = int(m.jnt_dofadr[rail]), int(m.jnt_dofadr[hinge])
        # the spring models' constitutive data, exactly as the kernel gets them
        self.tables = TableSet()
        self.row = pack(params, self.tables)
        self.c_hinge = params.effective_hinge_damping
        self._phi_end = params.stroke_angle_rad
        self._kend = params.end_stop_stiffness_Nm_per_rad
        self._cend = params.end_stop_damping_Nms_per_rad
        self._kgd = params.ground_stiffness_N_per_m
        self._cgd = params.ground_damping_Ns_per_m
        self._mu = params.ground_friction
        self._vtol = params.friction_velocity_tolerance_m_s
        self._jacp = np.zeros((3, m.nv))
        self._mass = np.zeros((m.nv, m.nv))
        self._force = np.zeros(3)
        self._zero3 = np.zeros(3)

    # ------------------------------------------------------------------------- forces --
    def _friction(self, mu_n: float, v_star: float, w: float) -> float:
        """Coulomb friction -mu F_n sat(x_P'/v_tol) with x_P' taken at the end of the step.

        The regularised law is stiff where it is linear (|x_P'| < v_tol: a viscous damper of
        mu F_n / v_tol on a foot of a few grams effective mass), beyond what an explicit step of
        1e-5 s can integrate, so it is always time-implicit: the foot's tangential velocity after
        the step is v = v* + dt w F (v* without friction, w the foot's inverse effective mass
        along x in this step), and F = -mu F_n sat(v / v_tol) is solved for in closed form (the
        law is monotone, so the solution is unique).
        """
        dt = self.dt
        vtol = self._vtol
        sgn = 1.0 if v_star > 0.0 else -1.0
        if (v_star - dt * w * mu_n * sgn) * sgn >= vtol:  # slides through the whole step
            return -mu_n * sgn
        v_end = v_star / (1.0 + dt * w * mu_n / vtol)  # sticks: the law is linear there
        return -mu_n * v_end / vtol

    def apply_forces(self) -> StepForces:
        """Set ``qfrc_applied`` for the coming step (positions and velocities must be current).

        The forces, with the kernel's definitions: the spring torque M_k, the end stop (a stiff
        spring-damper beyond the full stroke, pushes only) and the hinge damper act on the
        hinge joint; the ground spring-damper (pushes only) and Coulomb friction act at the
        foot site and MuJoCo maps them to the joints (``mj_applyFT``).

        The viscous terms (hinge, end-stop and ground dampers: a damping matrix C built with
        MuJoCo's foot Jacobian) use the velocity at the end of the step when the scheme is
        implicit, found with MuJoCo's mass matrix from (M + dt C) v1 = M v + dt Q, as our kernel
        does; with the explicit scheme they use the velocity at the step's start.
        """
        mj, m, d = self._mj, self.model, self.data
        dt = self.dt
        iy, ip = self.dy, self.dphi
        qvel = d.qvel
        vy, vp = float(qvel[iy]), float(qvel[ip])
        phi = float(d.qpos[self.qphi])
        foot = d.site_xpos[self.foot]
        foot_z = float(foot[2])
        jac = self._jacp
        mj.mj_jacSite(m, d, jac, None, self.foot)
        jxy, jxp, jzy, jzp = float(jac[0, iy]), float(jac[0, ip]), float(jac[2, iy]), float(
            jac[2, ip])
        foot_vz = jzy * vy + jzp * vp

        # the elastic parts, and which dampers act (decided at the step's start, as the kernel)
        mk = float(K.spring_torque(phi, self.row, self.tables.array)[0])
        over = phi - self._phi_end
        k_stop = c_stop = 0.0
        if over > 0.0:
            k_stop = self._kend * over
            if k_stop + self._cend * vp > 0.0:
                c_stop = self._cend
            else:
                k_stop = 0.0  # the stop would pull
        fk = c_ground = 0.0
        if foot_z < -CONTACT_ROUNDING_M:
            fk = -self._kgd * foot_z
            if fk - self._cgd * foot_vz > 0.0:
                c_ground = self._cgd
            else:
                fk = 0.0  # the damper would pull: the foot leaves faster than the ground recovers
        c_joint = self.c_hinge + c_stop
        # damping matrix C = c_joint e_phi e_phi^T + c_ground J_z^T J_z
        cyy = c_ground * jzy * jzy
        cyp = c_ground * jzy * jzp
        cpp = c_joint + c_ground * jzp * jzp
        # everything else: elastic torques, the ground spring, gravity and centrifugal (bias)
        bias = d.qfrc_bias
        qy = -float(bias[iy]) + fk * jzy
        qp = -float(bias[ip]) - (mk + k_stop) + fk * jzp

        mj.mj_fullM(m, d, self._mass)
        myy, myp, mpp = float(self._mass[iy, iy]), float(self._mass[iy, ip]), float(
            self._mass[ip, ip])
        ry = myy * vy + myp * vp + dt * qy
        rp = myp * vy + mpp * vp + dt * qp
        if self.implicit_damping:  # (M + dt C) v1 = M v + dt Q
            ayy, ayp, app = myy + dt * cyy, myp + dt * cyp, mpp + dt * cpp
        else:  # M v1 = M v + dt (Q - C v)
            ayy, ayp, app = myy, myp, mpp
            ry -= dt * (cyy * vy + cyp * vp)
            rp -= dt * (cyp * vy + cpp * vp)
        det = ayy * app - ayp * ayp
        v1y = (app * ry - ayp * rp) / det
        v1p = (ayy * rp - ayp * ry) / det
        vdy, vdp = (v1y, v1p) if self.implicit_damping else (vy, vp)

        # friction, with the normal force of this step
        mu_n = self._mu * (fk - c_ground * (jzy * vdy + jzp * vdp))
        ft = 0.0
        if mu_n > 0.0:
            zy = (app * jxy - ayp * jxp) / det  # (M + dt C)^-1 J_x^T
            zp = (ayy * jxp - ayp * jxy) / det
            ft = self._friction(mu_n, jxy * v1y + jxp * v1p, jxy * zy + jxp * zp)
            if self.implicit_damping:  # the dampers see the velocity friction leaves
                vdy += dt * ft * zy
                vdp += dt * ft * zp
        fn = fk - c_ground * (jzy * vdy + jzp * vdp)

        # hand the forces to MuJoCo: a torque on the hinge joint and a force at the foot
        hinge_damper = self.c_hinge * vdp
        qfrc = d.qfrc_applied
        qfrc[:] = 0.0
        qfrc[ip] = -(mk + k_stop) - c_joint * vdp
        self._force[0] = ft
        self._force[2] = fn
        mj.mj_applyFT(m, d, self._force, self._zero3, foot, self.leg, qfrc)
        return StepForces(fn, ft, k_stop + c_stop * vdp, over, hinge_damper, foot_z,
                          (jxy, jxp, jzy, jzp), (myy, myp, mpp))

    def _ratchet(self, mass: tuple[float, float, float]) -> tuple[float, float, float]:
        """The ratchet as a one-sided velocity projection: varphi' >= 0 while engaged.

        After MuJoCo's step, a leg turning back gets the constraint impulse lam on varphi alone
        (a torque between leg and chassis) that stops it: M dv = (0, lam), (q' + dv)_phi = 0,
        with MuJoCo's mass matrix of the step. Returns (lam, dv_y, dv_phi); zeros when the leg
        is not turning back.
        """
        vp = float(self.data.qvel[self.dphi])
        if not self.ratchet or vp >= 0.0:
            return 0.0, 0.0, 0.0
        myy, myp, mpp = mass
        lam = -vp * (myy * mpp - myp * myp) / myy
        return lam, myp * vp / myy, -vp

    def energy(self, velocity: np.ndarray | None = None) -> float:
        """Kinetic (MuJoCo) + gravitational (MuJoCo) + spring + end-stop + ground energy [J].

        ``velocity`` replaces ``qvel`` for the kinetic part; positions must be current.
        MuJoCo's potential is m g z of every body, i.e. M_t g y + m_l g a sin(theta): the same
        zero as the kernel's.
        """
        mj, m, d = self._mj, self.model, self.data
        p = self.params
        saved = d.qvel.copy()
        if velocity is not None:
            d.qvel[:] = velocity
        mj.mj_energyPos(m, d)
        mj.mj_energyVel(m, d)
        e = float(d.energy[0] + d.energy[1])
        d.qvel[:] = saved
        phi = float(d.qpos[self.qphi])
        v_spring = float(K.spring_torque(phi, self.row, self.tables.array)[1])
        over = phi - p.stroke_angle_rad
        v_stop = 0.5 * p.end_stop_stiffness_Nm_per_rad * over * over if over > 0.0 else 0.0
        foot_z = float(d.site_xpos[self.foot][2])
        v_ground = 0.5 * p.ground_stiffness_N_per_m * foot_z * foot_z if foot_z < 0.0 else 0.0
        return e + v_spring + v_stop + v_ground

    # ------------------------------------------------------------------------- stepping --
    def reset(self) -> float:
        """Put the lander at its touchdown state; returns the energy there [J].

        The velocity is then moved back half a step (v - dt/2 a), as the kernel starts: the
        semi-implicit Euler that MuJoCo runs becomes the leapfrog scheme with mid-step
        velocities, second order, and both engines start from the same discrete state.
        """
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        s0 = initial_state(self.params)
        d.qpos[self.qy] = s0[K.State.Y]
        d.qpos[self.qphi] = s0[K.State.PHI]
        d.qvel[self.dy] = s0[K.State.VY]
        d.qvel[self.dphi] = s0[K.State.VPHI]
        mj.mj_forward(m, d)  # kinematics for the forces
        e0 = self.energy()
        # the continuous acceleration at touchdown (the velocity is exact here)
        implicit, self.implicit_damping = self.implicit_damping, False
        self.apply_forces()
        self.implicit_damping = implicit
        mj.mj_forward(m, d)
        d.qvel[:] -= 0.5 * self.dt * d.qacc
        d.qfrc_applied[:] = 0.0
        d.time = 0.0
        return e0

    def run(self, duration_s: float) -> MujocoDrop:
        """Integrate ``duration_s`` seconds from touchdown; returns every step's state and the
        metrics (computed with the kernel's definitions, :func:`_accumulators`)."""
        mj, m, d = self._mj, self.model, self.data
        p = self.params
        t_wall = time.perf_counter()
        n = max(1, int(round(duration_s / self.dt)))
        dt = self.dt
        iy, ip = self.dy, self.dphi
        e0 = self.reset()
        y = np.empty(n + 1)
        phi = np.empty(n + 1)
        vy = np.empty(n + 1)
        vphi = np.empty(n + 1)
        acc = np.zeros(n + 1)
        fn_hist = np.zeros(n + 1)
        foot_z = np.empty(n + 1)
        y[0], phi[0] = d.qpos[self.qy], d.qpos[self.qphi]
        vy[0], vphi[0] = d.qvel[iy], d.qvel[ip]
        w_hinge = w_ground = w_friction = w_stop = w_ratchet = 0.0
        for k in range(1, n + 1):
            mj.mj_step1(m, d)  # kinematics, mass matrix and bias at the step's start
            f = self.apply_forces()
            mj.mj_step2(m, d)  # acceleration, then v += dt a, q += dt v
            lam, dvy, dvp = self._ratchet(f.mass)
            if lam != 0.0:
                d.qvel[iy] += dvy
                d.qvel[ip] += dvp
                d.qpos[self.qy] += dt * dvy  # scalar joints: q += dt v exactly
                d.qpos[self.qphi] += dt * dvp
            vy[k], vphi[k] = d.qvel[iy], d.qvel[ip]
            y[k], phi[k] = d.qpos[self.qy], d.qpos[self.qphi]
            # energy ledger: the work of each non-conservative force over the step, with the
            # mean of the velocities before and after it (the kernel's ledger)
            my = 0.5 * (vy[k - 1] + vy[k])
            mp = 0.5 * (vphi[k - 1] + vphi[k])
            jxy, jxp, jzy, jzp = f.jac
            w_hinge += f.hinge_damper * mp * dt
            if f.over > 0.0:
                w_stop += (f.stop - self._kend * f.over) * mp * dt
            if f.foot_z < -CONTACT_ROUNDING_M:
                w_ground += -(f.fn + self._kgd * f.foot_z) * (jzy * my + jzp * mp) * dt
            w_friction += -f.ft * (jxy * my + jxp * mp) * dt
            w_ratchet += -lam * mp
            acc[k] = (vy[k] - vy[k - 1]) / dt
            fn_hist[k] = f.fn
            foot_z[k - 1] = f.foot_z
        # the final state's derived quantities, and its velocity synchronised to the positions
        # with the continuous acceleration without friction, as the kernel's energy does
        mj.mj_forward(m, d)
        foot_z[n] = d.site_xpos[self.foot][2]
        implicit, self.implicit_damping = self.implicit_damping, False
        mu, self._mu = self._mu, 0.0
        self.apply_forces()
        self.implicit_damping, self._mu = implicit, mu
        mj.mj_forward(m, d)
        e_now = self.energy(d.qvel + 0.5 * dt * d.qacc)
        d.qfrc_applied[:] = 0.0
        t = dt * np.arange(n + 1)
        acc_row = _accumulators(p, t, y, vy, phi, acc, fn_hist, foot_z, dt)
        acc_row[K.Acc.W_HINGE] = w_hinge
        acc_row[K.Acc.W_GROUND] = w_ground
        acc_row[K.Acc.W_FRICTION] = w_friction
        acc_row[K.Acc.W_STOP] = w_stop
        acc_row[K.Acc.W_RATCHET] = w_ratchet
        metrics = metrics_from_acc(p, acc_row, initial_state(p), e0, e_now)
        return MujocoDrop(p, dt, t, y, vy, phi, vphi, acc, fn_hist, foot_z, metrics,
                          time.perf_counter() - t_wall)


def _accumulators(
    p: LanderParams,
    t: np.ndarray,
    y: np.ndarray,
    vy: np.ndarray,
    phi: np.ndarray,
    acc: np.ndarray,
    fn: np.ndarray,
    foot_z: np.ndarray,
    dt: float,
) -> np.ndarray:
    """A kernel accumulator row from a MuJoCo history, with the kernel's metric definitions.

    Index n is the state after n steps (positions at t_n, velocities mid-step); ``acc[k]`` and
    ``fn[k]`` belong to step k, from state k-1 to state k. The inversion is the first step k
    after which the chassis no longer moves down (v_k >= 0): positions are piecewise linear in
    time, so the lowest point is y_{k-1}, reached at t_{k-1}. E_d integrates F_n y' up to it.
    """
    a = np.zeros(K.N_ACC)
    a[K.Acc.T] = t[-1]
    steps = slice(1, None)
    a[K.Acc.PEAK_DEC] = acc[steps].max()
    a[K.Acc.PEAK_SF] = a[K.Acc.PEAK_DEC] + p.gravity_m_s2
    a[K.Acc.PEAK_FN] = max(0.0, fn[steps].max())
    a[K.Acc.Y_MIN] = y.min()
    a[K.Acc.CRASHED] = float(np.any(y[steps] <= 0.0))
    a[K.Acc.PHI_MAX] = max(0.0, phi[steps].max())
    over = np.flatnonzero(phi[steps] > p.stroke_angle_rad)
    a[K.Acc.BOTTOMED] = float(over.size > 0)
    a[K.Acc.T_BOTTOM] = t[1 + over[0]] if over.size else -1.0
    work = -fn[steps] * 0.5 * (vy[:-1] + vy[1:]) * dt  # F_n dy_G of each step
    up = np.flatnonzero(vy[steps] >= 0.0)
    if up.size:
        k = 1 + int(up[0])
        a[K.Acc.INVERTED] = 1.0
        a[K.Acc.T_INV] = t[k - 1]
        a[K.Acc.Y_INV] = y[k - 1]
        a[K.Acc.PEAK_DEC_STROKE] = acc[1 : k + 1].max()
        # the steps down, and the half step down before the lowest point
        a[K.Acc.ED] = float(work[: k - 1].sum() - fn[k] * 0.5 * vy[k - 1] * dt)
        a[K.Acc.Y_MAX_POST] = y[k - 1 :].max()
        a[K.Acc.LIFTOFF] = float(np.any(foot_z[k:] > 0.0))
    else:
        a[K.Acc.PEAK_DEC_STROKE] = a[K.Acc.PEAK_DEC]
        a[K.Acc.ED] = float(work.sum())
        a[K.Acc.T_INV] = math.nan
        a[K.Acc.Y_INV] = math.nan
        a[K.Acc.Y_MAX_POST] = -math.inf
    return a


# ---------------------------------------------------------------------- model check --
def check_model(params: LanderParams, n_states: int = 64, seed: int = 0) -> dict[str, float]:
    """Compare MuJoCo's kinematics and inertia with the kernel's hand-derived ones.

    At random states (y, varphi, y', varphi') with the foot in the air it compares the foot
    position with (s cos theta, y + s sin theta), the foot Jacobian with that of x_P, y_P, the
    joint-space inertia M(q) with the kernel's mass matrix, and MuJoCo's bias force (gravity and
    centrifugal terms) with the kernel's generalised forces less the spring torque. It also
    checks that the free fall at touchdown is y'' = -g, varphi'' = 0 (gravity handled alike).
    Returns the maximum relative differences (the foot position's is in metres).
    """
    mj = import_mujoco()
    lander = MujocoLander(params, 1e-5)
    m, d = lander.model, lander.data
    iy, ip = lander.dy, lander.dphi
    rng = np.random.default_rng(seed)
    tables = lander.tables.array
    row = lander.row
    s = params.leg_length_m
    full = np.zeros((m.nv, m.nv))
    jac = np.zeros((3, m.nv))
    worst = dict.fromkeys(("foot_position_m", "foot_jacobian", "mass_matrix", "bias_force"), 0.0)
    for _ in range(n_states):
        y = 1.0 + rng.uniform(0.0, 1.0)  # the foot well above the ground: no ground force
        phi = rng.uniform(-0.3, params.stroke_angle_rad)  # within the stroke: no end stop
        vy, vphi = rng.normal(0.0, 3.0), rng.normal(0.0, 30.0)
        d.qpos[lander.qy], d.qpos[lander.qphi] = y, phi
        d.qvel[iy], d.qvel[ip] = vy, vphi
        mj.mj_forward(m, d)
        th = params.rest_angle_rad + phi
        foot = np.array([s * math.cos(th), 0.0, y + s * math.sin(th)])
        worst["foot_position_m"] = max(worst["foot_position_m"],
                                       float(np.abs(d.site_xpos[lander.foot] - foot).max()))
        mj.mj_jacSite(m, d, jac, None, lander.foot)
        ours_jac = np.array([[0.0, -s * math.sin(th)], [1.0, s * math.cos(th)]])
        theirs_jac = jac[np.ix_([0, 2], [iy, ip])]
        worst["foot_jacobian"] = max(worst["foot_jacobian"],
                                     float(np.abs(theirs_jac - ours_jac).max() / s))
        mj.mj_fullM(m, d, full)
        f = K.forces(y, vy, phi, vphi, 0.0, row, tables)[0]
        mt, m12, m22, qy, qphi = f.m11, f.m12, f.m22, f.qy, f.qphi
        mk = float(K.spring_torque(phi, row, tables)[0])
        ours_m = np.array([[mt, m12], [m12, m22]])
        theirs_m = full[np.ix_([iy, ip], [iy, ip])]
        worst["mass_matrix"] = max(worst["mass_matrix"],
                                   float(np.abs(theirs_m - ours_m).max() / np.abs(ours_m).max()))
        # the kernel's Q without contact or stop is -bias - M_k e_phi
        ours_bias = -np.array([qy, qphi + mk])
        theirs_bias = np.array([d.qfrc_bias[iy], d.qfrc_bias[ip]])
        worst["bias_force"] = max(worst["bias_force"], float(
            np.abs(theirs_bias - ours_bias).max() / np.abs(ours_bias).max()))
    # free fall at the touchdown state, under gravity alone
    s0 = initial_state(params)
    mj.mj_resetData(m, d)
    d.qpos[lander.qy], d.qpos[lander.qphi] = s0[K.State.Y], s0[K.State.PHI]
    d.qvel[iy], d.qvel[ip] = s0[K.State.VY], s0[K.State.VPHI]
    mj.mj_forward(m, d)
    g = params.gravity_m_s2
    free_fall = max(abs(d.qacc[iy] + g), abs(d.qacc[ip]) * s) / g
    return {
        "max_foot_position_diff_m": worst["foot_position_m"],
        "max_rel_foot_jacobian_diff": worst["foot_jacobian"],
        "max_rel_mass_matrix_diff": worst["mass_matrix"],
        "max_rel_bias_force_diff": worst["bias_force"],
        "touchdown_free_fall_rel_diff": float(free_fall),
    }


# ------------------------------------------------------------------------ comparison --
@dataclass(frozen=True)
class Case:
    """One drop configuration compared between the engines (Table 2 otherwise)."""

    spring: str = "vrd"
    damped: bool = True
    friction: float = 0.0
    ratchet: bool = False
    drop_height_m: float = 0.5

    def params(self) -> LanderParams:
        return LanderParams(
            spring_model=self.spring,
            damped=self.damped,
            ground_friction=self.friction,
            drop_height_m=self.drop_height_m,
        )

    def label(self) -> str:
        return (f"H={self.drop_height_m:g} {self.spring} {'damped' if self.damped else 'undamped'}"
                f" mu={self.friction:g}{' ratchet' if self.ratchet else ''}")


@dataclass
class CaseResult:
    """The differences of one case in one damping scheme, and both engines' metrics."""

    case: Case
    damping: str
    traj_diff: dict[str, float]  # |MuJoCo - kernel| max over the drop / the kernel's range
    metric_diff: dict[str, float]  # |MuJoCo - kernel| / |kernel|
    flags_agree: bool
    ours: DropMetrics
    theirs: DropMetrics
    wall_mujoco_s: float
    history: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def max_rel_traj_diff(self) -> float:
        """The larger of the chassis height's and the leg angle's."""
        return max(self.traj_diff["y"], self.traj_diff["phi"])

    @property
    def max_rel_metric_diff(self) -> float:
        return max(self.metric_diff.values())

    @property
    def worst_metric(self) -> str:
        return max(self.metric_diff, key=self.metric_diff.__getitem__)

    @property
    def passed(self) -> bool:
        """Both bounds hold and the yes/no outcomes agree (the ratchet cases included)."""
        return (self.max_rel_traj_diff < BOUND_TRAJECTORY
                and self.max_rel_metric_diff < BOUND_METRIC and self.flags_agree)

    def to_dict(self) -> dict[str, Any]:
        c = self.case
        return {
            "spring": c.spring,
            "damped": c.damped,
            "friction": c.friction,
            "ratchet": c.ratchet,
            "drop_height_m": c.drop_height_m,
            "damping_scheme": self.damping,
            "bottomed_out": self.ours.bottomed_out,
            "max_rel_traj_diff": self.max_rel_traj_diff,
            "max_rel_metric_diff": self.max_rel_metric_diff,
            "worst_metric": self.worst_metric,
            "passed": self.passed,
            "traj_diff": self.traj_diff,
            "metric_diff": self.metric_diff,
            "flags_agree": self.flags_agree,
            "metrics_kernel": {k: getattr(self.ours, k) for k in COMPARED_METRICS},
            "metrics_mujoco": {k: getattr(self.theirs, k) for k in COMPARED_METRICS},
            "energy_balance_error_kernel_J": self.ours.energy_balance_error,
            "energy_balance_error_mujoco_J": self.theirs.energy_balance_error,
        }


def _rel_range(ours: np.ndarray, theirs: np.ndarray) -> float:
    span = float(ours.max() - ours.min())
    return float(np.abs(theirs - ours).max() / span) if span > 0.0 else 0.0


def compare_case(
    case: Case,
    dt: float = 1e-5,
    duration_s: float = 0.4,
    record_every: int = 10,
    schemes: Sequence[str] = ("implicit",),
    keep_history: bool = False,
) -> dict[str, CaseResult]:
    """Run ``case`` in our kernel and in MuJoCo (once per damping scheme), same step ``dt``.

    Trajectories (chassis height y and leg deflection varphi, bound; the chassis acceleration
    for information) are compared on the kernel's recording grid, every ``record_every`` steps,
    where both engines hold the state after the same number of equal steps. Metrics are the
    kernel's :class:`DropMetrics` and the same definitions applied to MuJoCo's every step.
    Returns one :class:`CaseResult` per scheme.
    """
    params = case.params()
    ours = simulate_drop(params, sim_dt=dt, duration_s=duration_s, ratchet=case.ratchet,
                         record_every=record_every)
    t_ours = ours.time - params.touchdown_time_s
    results = {}
    for scheme in schemes:
        theirs = MujocoLander(params, dt, ratchet=case.ratchet, damping=scheme).run(duration_s)
        idx = np.arange(ours.y.size) * record_every
        if not np.allclose(theirs.time[idx], t_ours, rtol=0.0, atol=1e-9):
            raise RuntimeError("the engines' time grids do not line up")
        traj = {
            "y": _rel_range(ours.y, theirs.y[idx]),
            "phi": _rel_range(ours.phi, theirs.phi[idx]),
            # sample 0 of the kernel's record is a placeholder (no step taken yet)
            "acceleration": _rel_range(ours.acceleration[1:], theirs.acceleration[idx][1:]),
        }
        metric = {}
        for name in COMPARED_METRICS:
            a, b = float(getattr(ours.metrics, name)), float(getattr(theirs.metrics, name))
            metric[name] = abs(b - a) / abs(a) if a != 0.0 else abs(b - a)
        flags = all(getattr(ours.metrics, f) == getattr(theirs.metrics, f)
                    for f in COMPARED_FLAGS)
        history = {}
        if keep_history:
            history = {
                "dt": np.array(dt),
                "t": t_ours,
                "y_kernel": ours.y,
                "y_mujoco": theirs.y[idx],
                "phi_kernel": ours.phi,
                "phi_mujoco": theirs.phi[idx],
                "acc_kernel": ours.acceleration,
                "acc_mujoco": theirs.acceleration[idx],
            }
        results[scheme] = CaseResult(case, scheme, traj, metric, flags, ours.metrics,
                                     theirs.metrics, theirs.wall_s, history)
    return results


def default_cases() -> list[Case]:
    """Every spring model, damped and undamped, without and with friction (mu = 0.3), free and
    ratcheted, for the nominal drop (H = 0.5 m, bottoms out without friction) and H = 0.3 m."""
    return [
        Case(spring, damped, mu, ratchet, height)
        for height in (0.5, 0.3)
        for spring in SPRING_MODELS
        for damped in (True, False)
        for mu in (0.0, 0.3)
        for ratchet in (False, True)
    ]


def quick_cases() -> list[Case]:
    """Two drops that between them exercise every force: the nominal Table 2 drop (bottoms out
    on the end stop) and an undamped, ratcheted drop with friction that does not."""
    return [
        Case(),
        Case(spring="preloaded", damped=False, friction=0.3, ratchet=True, drop_height_m=0.3),
    ]


def explicit_convergence(
    case: Case, steps: Sequence[float] = (2e-5, 1e-5, 5e-6, 2.5e-6), duration_s: float = 0.4
) -> list[dict[str, float]]:
    """The explicit-damping differences of ``case`` against the step: first order in dt when
    they are the two schemes' discretisation and not a difference of the models."""
    rows = []
    for dt in steps:
        r = compare_case(case, dt=dt, duration_s=duration_s,
                         record_every=max(1, int(round(1e-4 / dt))), schemes=("explicit",))
        e = r["explicit"]
        rows.append({"dt": dt, "max_rel_traj_diff": e.max_rel_traj_diff,
                     "max_rel_metric_diff": e.max_rel_metric_diff})
    return rows


# ---------------------------------------------------------------------------- output --
def overlay_plot(results: dict[str, CaseResult], path: Path) -> None:
    """Chassis height, leg angle and deceleration of both engines against time (one case),
    and their relative differences per damping scheme on a log scale."""
    import matplotlib  # noqa: PLC0415 (optional, only for the plot)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    first = next(iter(results.values()))
    h = first.history
    params = first.case.params()
    t = h["t"]
    th0 = math.degrees(params.rest_angle_rad)
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax_y, ax_th, ax_a, ax_d = axes
    ax_y.plot(t, h["y_kernel"], lw=2.0, label="vrd-gym kernel")
    ax_th.plot(t, th0 + np.degrees(h["phi_kernel"]), lw=2.0, label="vrd-gym kernel")
    ax_a.plot(t[1:], h["acc_kernel"][1:], lw=2.0, label="vrd-gym kernel")
    styles = {"implicit": ("--", "C1"), "explicit": (":", "C3")}
    for scheme, r in results.items():
        ls, color = styles[scheme]
        label = f"MuJoCo ({scheme} damping)"
        ax_y.plot(t, r.history["y_mujoco"], ls=ls, color=color, label=label)
        ax_th.plot(t, th0 + np.degrees(r.history["phi_mujoco"]), ls=ls, color=color, label=label)
        ax_a.plot(t[1:], r.history["acc_mujoco"][1:], ls=ls, color=color, label=label)
        for key, marker in (("y", "-"), ("phi", "-.")):
            ours, theirs = r.history[f"{key}_kernel"], r.history[f"{key}_mujoco"]
            rel = np.abs(theirs - ours) / np.ptp(ours)
            ax_d.semilogy(t, np.maximum(rel, 1e-17), ls=marker, color=color,
                          label=f"{'y' if key == 'y' else 'varphi'}, {scheme}")
    ax_d.axhline(BOUND_TRAJECTORY, color="k", lw=0.8, ls="--", label="bound")
    ax_y.set_ylabel("chassis height y [m]")
    ax_th.set_ylabel("leg angle theta [deg]")
    ax_a.set_ylabel("deceleration y'' [m/s^2]")
    ax_d.set_ylabel("|MuJoCo - kernel| / range")
    ax_d.set_xlabel("time since touchdown [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    ax_y.set_title(f"vrd-gym kernel vs MuJoCo: {first.case.label()}\n"
                   f"step {float(h['dt']):g} s in both, compared every {t[1] - t[0]:g} s")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _case_rows(results: list[dict[str, CaseResult]], primary: str) -> list[dict[str, Any]]:
    rows = []
    for by_scheme in results:
        row = by_scheme[primary].to_dict()
        for scheme, r in by_scheme.items():
            if scheme == primary:
                continue
            row[f"{scheme}_max_rel_traj_diff"] = r.max_rel_traj_diff
            row[f"{scheme}_max_rel_metric_diff"] = r.max_rel_metric_diff
            row[f"{scheme}_worst_metric"] = r.worst_metric
            row[f"{scheme}_passed"] = r.passed
        rows.append(row)
    return rows


def _print_table(results: list[dict[str, CaseResult]], schemes: Sequence[str],
                 model_check: dict[str, float], settings: dict[str, Any]) -> None:
    from rich.console import Console  # noqa: PLC0415 (optional, only for the table)
    from rich.markup import escape  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    console = Console()
    if not console.is_terminal:  # a pipe or a file: the table's full width, never truncated
        console = Console(width=max(console.width, 160))
    table = Table(title=f"vrd-gym kernel vs MuJoCo: max relative differences (dt = "
                        f"{settings['dt_s']:g} s, {settings['duration_s']:g} s after touchdown; "
                        f"bounds: trajectories {BOUND_TRAJECTORY:g}, metrics {BOUND_METRIC:g})")
    for col in ("H [m]", "spring", "damped", "mu", "ratchet", "bottoms out"):
        table.add_column(escape(col), no_wrap=True)
    for scheme in schemes:
        table.add_column(f"{scheme[:4]}. traj", justify="right", no_wrap=True)
        table.add_column(f"{scheme[:4]}. metric", justify="right", no_wrap=True)
    table.add_column("ok " + "/".join(scheme[:4] + "." for scheme in schemes), no_wrap=True)

    def fmt(x: float, bound: float) -> str:
        text = f"{x:.1e}"
        return text if x < bound else f"[bold red]{text}[/]"

    for by_scheme in results:
        first = by_scheme[schemes[0]]
        c = first.case
        cells = [f"{c.drop_height_m:g}", c.spring, "yes" if c.damped else "no", f"{c.friction:g}",
                 "yes" if c.ratchet else "no", "yes" if first.ours.bottomed_out else "no"]
        for scheme in schemes:
            r = by_scheme[scheme]
            cells += [fmt(r.max_rel_traj_diff, BOUND_TRAJECTORY),
                      fmt(r.max_rel_metric_diff, BOUND_METRIC)]
        cells.append("/".join(("yes" if by_scheme[s].passed else "[bold red]no[/]")
                              for s in schemes))
        table.add_row(*cells)
    console.print(table)
    mc = ", ".join(f"{k} {v:.1e}" for k, v in model_check.items())
    console.print(f"model check (MuJoCo vs hand-derived, random states): {mc}")
    for scheme in schemes:
        rs = [by_scheme[scheme] for by_scheme in results]
        worst = max(rs, key=lambda r: r.max_rel_metric_diff)
        console.print(
            f"{scheme} damping: max trajectory diff {max(r.max_rel_traj_diff for r in rs):.2e}, "
            f"max metric diff {worst.max_rel_metric_diff:.2e} ({worst.worst_metric}, "
            f"{worst.case.label()}), {sum(r.passed for r in rs)}/{len(rs)} within the bounds")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.crossval_mujoco",
        description="Cross-validate the lander dynamics against MuJoCo.",
    )
    parser.add_argument("--out", type=Path, default=Path("results/crossval"),
                        help="folder for the overlay plot and the JSON (default results/crossval)")
    parser.add_argument("--json", action="store_true", help="print one JSON object only")
    parser.add_argument("--dt", type=float, default=1e-5, help="step of both engines [s]")
    parser.add_argument("--duration", type=float, default=0.4,
                        help="simulated time after touchdown [s]")
    parser.add_argument("--damping", choices=("both", *DAMPING_SCHEMES), default="both",
                        help="MuJoCo damping scheme(s); the first is the primary (default both)")
    parser.add_argument("--quick", action="store_true", help="only the two drops of the test")
    parser.add_argument("--convergence", action="store_true",
                        help="also halve the step for the explicit scheme's worst case")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.dt) and 0.0 < args.dt <= 1e-3):
        parser.error(f"--dt must be in (0, 1e-3] s; got {args.dt!r}")
    if not (math.isfinite(args.duration) and args.duration > 0.0):
        parser.error(f"--duration must be positive; got {args.duration!r}")
    try:
        import_mujoco()
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    schemes = DAMPING_SCHEMES if args.damping == "both" else (args.damping,)
    primary = schemes[0]
    record_every = max(1, int(round(1e-4 / args.dt)))  # a 1e-4 s comparison grid
    settings = {"dt_s": args.dt, "duration_s": args.duration, "record_every": record_every,
                "primary_damping_scheme": primary, "bound_traj": BOUND_TRAJECTORY,
                "bound_metric": BOUND_METRIC}
    model_check = check_model(LanderParams())
    cases = quick_cases() if args.quick else default_cases()
    results = [
        compare_case(case, dt=args.dt, duration_s=args.duration, record_every=record_every,
                     schemes=schemes, keep_history=(case == Case()))
        for case in cases
    ]
    nominal = next((r for r in results if r[primary].case == Case()), None)
    plot_path = args.out / "crossval_mujoco.png"
    if nominal is not None:
        overlay_plot(nominal, plot_path)
    payload: dict[str, Any] = {
        "cases": _case_rows(results, primary),
        "settings": settings,
        "model_check": model_check,
        "plot": str(plot_path) if nominal is not None else None,
    }
    if args.convergence and "explicit" in schemes:
        worst = max(results, key=lambda r: r["explicit"].max_rel_traj_diff)["explicit"].case
        payload["explicit_convergence"] = {
            "case": worst.label(),
            "rows": explicit_convergence(worst, duration_s=args.duration),
        }
    payload = json_safe(payload)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "crossval_mujoco.json").write_text(json.dumps(payload, indent=1, allow_nan=False))
    all_ok = all(r[primary].passed for r in results)
    if args.json:
        print(json.dumps(payload, allow_nan=False))
        return 0 if all_ok else 1
    _print_table(results, schemes, model_check, settings)
    if "explicit_convergence" in payload:
        conv = payload["explicit_convergence"]
        print(f"explicit damping, step halving for {conv['case']}:")
        for row in conv["rows"]:
            print(f"  dt {row['dt']:.2e} s: traj {row['max_rel_traj_diff']:.2e}, "
                  f"metric {row['max_rel_metric_diff']:.2e}")
    if nominal is not None:
        print(f"overlay plot: {plot_path}")
    return 0 if all_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

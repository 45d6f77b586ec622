"""Cross-validation of the planar (3 d.o.f.) model against the three-legged lander in MuJoCo, in 3D.

The lander is built in MJCF as a free body (the chassis, 6 d.o.f.) carrying three hinged legs at
120 deg about its axis (9 d.o.f. in all), nothing symmetric imposed. MuJoCo computes the
kinematics, the 9x9 mass matrix, gravity and the velocity-product forces, the feet's Jacobians
in 3D and the integration of the free joint's position and orientation; the force laws are those
of the planar kernel applied at each of the three feet in 3D (the spring models, end stops and
hinge dampers on each hinge; at each foot the ground's spring-damper along the normal and the
regularised Coulomb friction in the ground's plane, both tangential directions; the chassis'
lower corners), and the same time discretisation (implicit damping, the one-step no-adhesion
memory, the predictor-linearised implicit friction now on three feet in 2D, the ratchets as a
3-constraint LCP), so that whatever differs is a difference of the models: the planar model's
reduction of legs 2 and 3 to one coordinate against MuJoCo's 3D multibody.

In symmetric conditions (the slope's fall line in the plane of leg 1) the 3D lander's motion
must stay in the plane: its roll, yaw and sideways motion, and the difference between legs 2 and
3, at round-off. ``python -m experiments.crossval_planar`` prints the comparison of every case;
``--json`` one JSON object. MuJoCo is an optional extra (``pip install 'vrd-gym[mujoco]'``).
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
from typing import Any

import numpy as np

from vrd_gym.jsonsafe import json_safe
from vrd_gym.params import SPRING_MODELS
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics import planar_kernel as PK
from vrd_gym.physics.model import TableSet
from vrd_gym.physics.planar_metrics import (
    PlanarMetrics,
    landing_constants,
    metrics_array,
    metrics_from_row,
)
from vrd_gym.physics.planar_model import initial_acc, pack_planar, touchdown
from vrd_gym.simulation_planar import DEFAULT_PLANAR_SIM_DT, simulate_planar_landing

__all__ = [
    "BOUND_METRIC",
    "BOUND_OUT_OF_PLANE",
    "BOUND_TRAJECTORY",
    "COMPARED_METRICS",
    "Case",
    "MujocoPlanarLander",
    "check_model",
    "compare_case",
    "default_cases",
    "import_mujoco",
    "lander_mjcf",
    "main",
    "quick_cases",
]

#: Bounds: trajectories (relative), metrics (relative), out-of-plane motion (positions and angles
#: absolute, m / rad; velocities relative to the landing's own).
BOUND_TRAJECTORY = 1e-3
BOUND_METRIC = 5e-3
BOUND_OUT_OF_PLANE = 1e-9

#: Metrics compared between the models (relative difference), and flags that must agree.
COMPARED_METRICS: tuple[str, ...] = (
    "peak_deceleration", "peak_deceleration_stroke", "peak_acceleration_magnitude", "Y_d", "E_d",
    "deceleration_time", "rebound_height", "max_deflection_leg1", "max_deflection_legs23",
    "max_pitch", "max_pitch_rate", "slide_distance", "min_stability_margin", "peak_ground_force",
    "dissipated_hinge", "dissipated_ground", "dissipated_friction",
)
COMPARED_FLAGS: tuple[str, ...] = ("inverted", "bottomed_out", "lifted_off", "crashed",
                                   "tipped_over")

_SQ3 = math.sqrt(3.0) / 2.0

#: The planar kernel's contact rounding (penetrations below it are none), applied alike here.
CONTACT_ROUNDING_M = PK.CONTACT_ROUNDING_M


def import_mujoco() -> ModuleType:
    """Import MuJoCo, or raise ``ImportError`` saying how to install the optional extra."""
    try:
        import mujoco  # noqa: PLC0415 (optional dependency, imported on use)
    except ImportError as exc:
        raise ImportError(
            "the MuJoCo cross-validation needs the 'mujoco' package, an optional extra of "
            "vrd-gym: pip install 'vrd-gym[mujoco]'") from exc
    return mujoco


# ------------------------------------------------------------------------------ the model --
def _leg_frames(params: PlanarLanderParams):
    """Each leg's hinge (body frame) and its rest frame's x (along the leg) and y (the hinge
    axis, e_i x e_u) axes. MuJoCo's world: X the planar x, Z up, Y = -(planar z)."""
    th0 = params.leg.rest_angle_rad
    rh = params.hinge_radius_m
    out = []
    # planar radial directions e_1 = e_r, e_2,3 = -1/2 e_r +- sqrt3/2 e_n, with e_n = -Y
    for radial in (np.array([1.0, 0.0, 0.0]), np.array([-0.5, -_SQ3, 0.0]),
                   np.array([-0.5, _SQ3, 0.0])):
        up = np.array([0.0, 0.0, 1.0])
        along = math.cos(th0) * radial + math.sin(th0) * up
        hinge_axis = np.cross(radial, up)
        out.append((rh * radial, along, hinge_axis))
    return out


def lander_mjcf(params: PlanarLanderParams, timestep: float) -> str:
    """The MJCF of the three-legged lander: a free chassis with the hinge circle's centre O as
    its origin and three legs whose joint angles are their deflections varphi (the legs' frames
    are their rest poses, their hinge axes e_i x e_u, so a positive angle turns a leg up)."""
    leg = params.leg
    ml, a, s = leg.leg_mass_kg, leg.leg_com_distance_m, leg.leg_length_m
    iq, iax = leg.leg_inertia_about_com_kgm2, params.leg_axial_inertia_kgm2
    mc, h, ic = params.chassis_mass_kg, params.chassis_com_height_m, params.chassis_pitch_inertia
    iyaw = params.chassis_yaw_inertia
    rc, zb, zt = params.chassis_radius_m, params.chassis_bottom_m, params.chassis_top_m
    legs = []
    for k, (hinge, along, axis) in enumerate(_leg_frames(params), start=1):
        xy = " ".join(f"{float(v)!r}" for v in (*along, *axis))
        pos = " ".join(f"{float(v)!r}" for v in hinge)
        legs.append(f"""
      <body name="leg{k}" pos="{pos}" xyaxes="{xy}">
        <joint name="hinge{k}" type="hinge" axis="0 1 0" damping="0" armature="0"/>
        <inertial pos="{a!r} 0 0" mass="{ml!r}" diaginertia="{max(iax, 1e-12)!r} {iq!r} {iq!r}"/>
        <site name="foot{k}" pos="{s!r} 0 0"/>
      </body>""")
    corners = "".join(f"""
      <site name="corner{k}" pos="{u!r} 0 {w!r}"/>"""
                      for k, (u, w) in enumerate(((rc, zb), (-rc, zb), (rc, zt), (-rc, zt))))
    legs_xml = "".join(legs)
    return f"""
<mujoco model="vrd-three-legged-lander">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{timestep!r}" integrator="Euler" gravity="0 0 {-leg.gravity_m_s2!r}">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>
    <body name="chassis" pos="0 0 1">
      <freejoint name="free"/>
      <inertial pos="0 0 {h!r}" mass="{mc!r}" diaginertia="{ic!r} {ic!r} {iyaw!r}"/>
      {corners}{legs_xml}
    </body>
  </worldbody>
</mujoco>
"""


@dataclass
class Record:
    """What one MuJoCo step hands to the comparison and the metrics."""

    planar: np.ndarray  # the 3D state mapped to the planar one (x, y, psi, phi1, phi23, rates)
    out_of_plane: np.ndarray  # |sideways|, |tilt of the pitch axis|, |phi2 - phi3|, rates
    phi: np.ndarray  # the three deflections


class MujocoPlanarLander:
    """The MJCF lander stepped with the planar kernel's force laws and time scheme, in 3D."""

    def __init__(self, params: PlanarLanderParams, dt: float, ratchet: bool = False,
                 damping: float | None = None):
        mj = import_mujoco()
        self._mj = mj
        self.params = params
        self.dt = float(dt)
        self.ratchet = bool(ratchet)
        self.model = mj.MjModel.from_xml_string(lander_mjcf(params, self.dt))
        self.data = mj.MjData(self.model)
        m = self.model
        if m.nv != 9:
            raise RuntimeError(f"the lander must have 9 degrees of freedom, has {m.nv}")
        self.chassis = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "chassis")
        self.feet = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, f"foot{k}") for k in (1, 2, 3)]
        self.corner_sites = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, f"corner{k}")
                             for k in range(4)]
        self.hinge_dof = [int(m.jnt_dofadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, f"hinge{k}")])
                          for k in (1, 2, 3)]
        self.hinge_qpos = [int(m.jnt_qposadr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT,
                                                           f"hinge{k}")]) for k in (1, 2, 3)]
        self.tables = TableSet()
        self.row = pack_planar(params, self.tables)
        leg = params.leg
        self.c_hinge = leg.effective_hinge_damping if damping is None else float(damping)
        a = params.slope_rad
        self.n = np.array([math.sin(a), 0.0, math.cos(a)])
        self.t = np.array([math.cos(a), 0.0, -math.sin(a)])
        self.side = np.array([0.0, 1.0, 0.0])
        self.kgd = leg.ground_stiffness_N_per_m
        self.kun = params.soil_unloading_stiffness_N_per_m
        self.cgd = leg.ground_damping_Ns_per_m
        self.mu = leg.ground_friction
        self.vtol = leg.friction_velocity_tolerance_m_s
        self.phi_end = leg.stroke_angle_rad
        self.kend = leg.end_stop_stiffness_Nm_per_rad
        self.cend = leg.end_stop_damping_Nms_per_rad
        self.dent = np.zeros(3)
        self.pulled = np.zeros(3, dtype=bool)
        self._jac = np.zeros((3, m.nv))
        self._mass = np.zeros((m.nv, m.nv))

    # ---------------------------------------------------------------------- the state --
    def set_planar_state(self, st: np.ndarray) -> None:
        """Put the 3D lander in the planar state ``st`` (STATE layout), its motion in the plane."""
        d = self.data
        x, y, psi = st[PK.STATE.X], st[PK.STATE.Y], st[PK.STATE.PITCH]
        d.qpos[0:3] = (x, 0.0, y)
        d.qpos[3:7] = (math.cos(psi / 2), 0.0, -math.sin(psi / 2), 0.0)  # about -Y
        d.qvel[0:3] = (st[PK.STATE.VX], 0.0, st[PK.STATE.VY])
        d.qvel[3:6] = (0.0, -st[PK.STATE.VPITCH], 0.0)  # body frame (its Y is the world's)
        for k, (qa, da) in enumerate(zip(self.hinge_qpos, self.hinge_dof, strict=True)):
            which = PK.STATE.PHI1 if k == 0 else PK.STATE.PHI23
            d.qpos[qa] = st[which]
            d.qvel[da] = st[which + 5]
        self.dent[:] = (st[PK.STATE.DENT1], st[PK.STATE.DENT23], st[PK.STATE.DENT23])

    def planar_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The planar state of the 3D lander (legs 2-3 averaged), and its out-of-plane motion:
        |sideways position|, |sideways velocity|, the tilt of its pitch axis from the world's
        (roll and yaw), the angular velocity off that axis, and |phi2 - phi3|, |phi2' - phi3'|."""
        d = self.data
        q = d.qpos
        w, qy = q[3], q[5]
        rot = np.zeros(9)
        self._mj.mju_quat2Mat(rot, q[3:7])
        rot = rot.reshape(3, 3)
        psi = 2.0 * math.atan2(-qy, w)
        omega_body = d.qvel[3:6]
        phi = [q[a] for a in self.hinge_qpos]
        vphi = [d.qvel[a] for a in self.hinge_dof]
        st = np.zeros(PK.N_STATE)
        st[PK.STATE.X] = q[0]
        st[PK.STATE.Y] = q[2]
        st[PK.STATE.PITCH] = psi
        st[PK.STATE.PHI1] = phi[0]
        st[PK.STATE.PHI23] = 0.5 * (phi[1] + phi[2])
        st[PK.STATE.VX] = d.qvel[0]
        st[PK.STATE.VY] = d.qvel[2]
        st[PK.STATE.VPITCH] = -omega_body[1]
        st[PK.STATE.VPHI1] = vphi[0]
        st[PK.STATE.VPHI23] = 0.5 * (vphi[1] + vphi[2])
        st[PK.STATE.DENT1] = self.dent[0]
        st[PK.STATE.DENT23] = 0.5 * (self.dent[1] + self.dent[2])
        tilt = math.hypot(rot[0, 1], rot[2, 1])  # the body's Y axis off the world's Y
        out = np.array([abs(q[1]), abs(d.qvel[1]), tilt, math.hypot(omega_body[0], omega_body[2]),
                        abs(phi[1] - phi[2]), abs(vphi[1] - vphi[2])])
        return st, out

    # --------------------------------------------------------------------- the forces --
    def _forces(self, v: np.ndarray, implicit_ready: bool = True):
        """Generalised forces without damping Q, the damping matrix C, and the contacts, at the
        current positions (MuJoCo's kinematics, mass matrix and bias must be current)."""
        mj, m, d = self._mj, self.model, self.data
        nv = m.nv
        q_force = -d.qfrc_bias.copy()
        c_mat = np.zeros((nv, nv))
        contacts = []
        for k, site in enumerate(self.feet):
            mj.mj_jacSite(m, d, self._jac, None, site)
            jac = self._jac.copy()
            p = d.site_xpos[site]
            dist = float(self.n @ p)
            jn = self.n @ jac
            vn = float(jn @ v)
            pen = -dist
            dent_e = max(self.dent[k], pen)
            f_free = self.kgd * pen + (self.kun - self.kgd) * (pen - dent_e)
            contact = pen > CONTACT_ROUNDING_M and f_free > 0.0 and f_free - self.cgd * vn > 0.0
            fk = f_free if contact else 0.0
            cg = self.cgd if contact else 0.0
            self.dent[k] = dent_e
            if self.pulled[k]:
                fk = cg = 0.0
            q_force += fk * jn
            c_mat += cg * np.outer(jn, jn)
            contacts.append(dict(jn=jn, jt=self.t @ jac, js=self.side @ jac, fk=fk, cg=cg,
                                 f_free=f_free, dist=dist))
        # the chassis' lower corner of each pair (the planar kernel's rule)
        rot = d.xmat[self.chassis].reshape(3, 3)
        lower = 1 if float(self.n @ rot[:, 0]) > 0.0 else 0  # -R_c corner lower
        corners = []
        for site in (self.corner_sites[lower], self.corner_sites[2 + lower]):
            mj.mj_jacSite(m, d, self._jac, None, site)
            jn = self.n @ self._jac
            dist = float(self.n @ d.site_xpos[site])
            vn = float(jn @ v)
            f_free = -self.kgd * dist
            contact = dist < -CONTACT_ROUNDING_M and f_free - self.cgd * vn > 0.0
            fk = f_free if contact else 0.0
            cg = self.cgd if contact else 0.0
            q_force += fk * jn
            c_mat += cg * np.outer(jn, jn)
            corners.append(dict(jn=jn.copy(), fk=fk, cg=cg, f_free=f_free, dist=dist))
        # the hinges: spring models, end stops, dampers
        stops = []
        for k, dof in enumerate(self.hinge_dof):
            phi = float(d.qpos[self.hinge_qpos[k]])
            mk = float(PK.spring_torque(phi, self.row, self.tables.array)[0])
            over = phi - self.phi_end
            ks_free = self.kend * over
            stop = over > 0.0 and ks_free + self.cend * v[dof] > 0.0
            ks = ks_free if stop else 0.0
            cs = self.cend if stop else 0.0
            q_force[dof] -= mk + ks
            c_mat[dof, dof] += self.c_hinge + cs
            stops.append(dict(over=over, ks=ks, cs=cs))
        return q_force, c_mat, contacts, corners, stops

    def _mass_matrix(self) -> np.ndarray:
        self._mj.mj_fullM(self.model, self.data, self._mass)
        return self._mass.copy()

    def _friction(self, a_mat, v_star, contacts):
        """The planar kernel's implicit friction on all three feet, each in 2D (t and the
        sideways direction): the law linearised at a sliding predictor's speed, then Newton's
        iterations on the implicit law."""
        if self.mu == 0.0:
            return v_star, np.zeros((3, 2))
        jt = np.array([row for c in contacts for row in (c["jt"], c["js"])])  # (6, nv)
        z = np.linalg.solve(a_mat, jt.T)  # (nv, 6)
        w = jt @ z
        u_star = jt @ v_star
        mun = np.array([self.mu * (c["fk"] - c["cg"] * float(c["jn"] @ v_star)) for c in contacts])
        f_slide = np.zeros(6)
        dirs = np.zeros((3, 2))
        for k in range(3):
            uk = u_star[2 * k : 2 * k + 2]
            norm = math.hypot(uk[0], uk[1])
            if k == 0:  # foot 1 never leaves the plane: the planar kernel's sign rule
                dirs[k] = (1.0 if uk[0] > 0.0 else -1.0, 0.0)
            elif norm > 0.0:
                dirs[k] = uk / norm
            f_slide[2 * k : 2 * k + 2] = -mun[k] * dirs[k]
        u_pred = u_star + self.dt * (w @ f_slide)
        coef = np.zeros(6)
        for k in range(3):
            speed = float(dirs[k] @ u_pred[2 * k : 2 * k + 2])
            ck = mun[k] / max(speed, self.vtol) if mun[k] > 0.0 else 0.0
            coef[2 * k : 2 * k + 2] = ck
        u = np.linalg.solve(np.eye(6) + self.dt * w * coef[None, :], u_star)
        # Newton's method on the implicit law from there, the iterate with the smallest
        # residual kept (the kernel's FRICTION_NEWTON_STEPS)
        best_r, best_f = math.inf, np.zeros(6)
        for it in range(PK.FRICTION_NEWTON_STEPS + 1):
            f = np.zeros(6)
            k_mat = np.zeros((6, 6))
            for k in range(3):
                uk = u[2 * k : 2 * k + 2]
                speed = math.hypot(uk[0], uk[1])
                ck = mun[k] / max(speed, self.vtol) if mun[k] > 0.0 else 0.0
                f[2 * k : 2 * k + 2] = -ck * uk
                across = np.eye(2) - (np.outer(uk, uk) / (speed * speed) if speed >= self.vtol
                                      else 0.0)
                k_mat[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = ck * across
            g = u - u_star - self.dt * (w @ f)
            r = float(g @ g)
            if r < best_r:
                best_r, best_f = r, f
            if it < PK.FRICTION_NEWTON_STEPS:
                u = u - np.linalg.solve(np.eye(6) + self.dt * (w @ k_mat), g)
        f = best_f
        return v_star + self.dt * (z @ f), f.reshape(3, 2)

    def _ratchet(self, mass, v):
        """The ratchets as one-sided velocity constraints on the three deflections (legs 2 and 3
        engaged together with leg 1 here): the 3-constraint LCP, by enumeration."""
        if not self.ratchet:
            return v, np.zeros(3)
        e = np.zeros((mass.shape[0], 3))
        for k, dof in enumerate(self.hinge_dof):
            e[dof, k] = 1.0
        minv_e = np.linalg.solve(mass, e)
        kmat = e.T @ minv_e
        b = e.T @ v
        best = None
        for mask in range(8):
            active = [k for k in range(3) if mask >> k & 1]
            lam = np.zeros(3)
            if active:
                sub = kmat[np.ix_(active, active)]
                lam[active] = np.linalg.solve(sub, -b[active])
            w = b + kmat @ lam
            if np.all(lam >= 0.0) and np.all(w >= -1e-14 * (1 + abs(b).max())):
                best = lam
                break
        if best is None:
            raise RuntimeError("the ratchet LCP has no solution")
        v_new = v + minv_e @ best
        for k, dof in enumerate(self.hinge_dof):
            if best[k] > 0.0:
                v_new[dof] = 0.0
        return v_new, best

    # ---------------------------------------------------------------------- stepping --
    def continuous_acceleration(self) -> np.ndarray:
        """q'' of the continuous model without friction at the current state (for the leapfrog
        start and the energy's synchronised velocity, as the kernel)."""
        mj, m, d = self._mj, self.model, self.data
        mj.mj_forward(m, d)
        dent, pulled = self.dent.copy(), self.pulled.copy()
        self.pulled[:] = False
        v = d.qvel.copy()
        q_force, c_mat, *_ = self._forces(v)
        self.dent[:], self.pulled[:] = dent, pulled
        return np.linalg.solve(self._mass_matrix(), q_force - c_mat @ v)

    def energy(self, half_step: bool) -> float:
        """Kinetic + gravitational (MuJoCo's) + springs + stops + soil + corners [J], with the
        velocity synchronised to the positions (``half_step``) as the kernel's."""
        mj, m, d = self._mj, self.model, self.data
        saved = d.qvel.copy()
        if half_step:
            d.qvel[:] = saved + 0.5 * self.dt * self.continuous_acceleration()
        mj.mj_forward(m, d)
        mj.mj_energyPos(m, d)
        mj.mj_energyVel(m, d)
        e = float(d.energy[0] + d.energy[1])
        d.qvel[:] = saved
        mj.mj_forward(m, d)
        for k in range(3):
            phi = float(d.qpos[self.hinge_qpos[k]])
            e += float(PK.spring_torque(phi, self.row, self.tables.array)[1])
            over = phi - self.phi_end
            e += 0.5 * self.kend * over * over if over > 0.0 else 0.0
            pen = -float(self.n @ d.site_xpos[self.feet[k]])
            dent_e = max(self.dent[k], pen)
            f_free = self.kgd * pen + (self.kun - self.kgd) * (pen - dent_e)
            e += f_free * f_free / (2.0 * self.kun) if f_free > 0.0 else 0.0
        rot = d.xmat[self.chassis].reshape(3, 3)
        lower = 1 if float(self.n @ rot[:, 0]) > 0.0 else 0
        for site in (self.corner_sites[lower], self.corner_sites[2 + lower]):
            dist = float(self.n @ d.site_xpos[site])
            e += 0.5 * self.kgd * dist * dist if dist < 0.0 else 0.0
        return e

    def plastic(self) -> float:
        """The plastic soil's dissipation so far [J] (from the dents, as the kernel's)."""
        return float(sum(0.5 * (self.kgd - self.kgd**2 / self.kun) * dnt * dnt
                         for dnt in self.dent))

    def step(self) -> dict:
        """One substep of the planar kernel's scheme on the 3D model; returns its forces."""
        mj, m, d = self._mj, self.model, self.data
        dt = self.dt
        mj.mj_step1(m, d)  # kinematics, mass matrix, bias at the step's start
        v0 = d.qvel.copy()
        mass = self._mass_matrix()
        q_force, c_mat, contacts, corners, stops = self._forces(v0)
        a_mat = mass + dt * c_mat
        v_star = np.linalg.solve(a_mat, mass @ v0 + dt * q_force)
        v1, friction = self._friction(a_mat, v_star, contacts)
        normals = [c["fk"] - c["cg"] * float(c["jn"] @ v1) for c in contacts]
        corner_n = [c["fk"] - c["cg"] * float(c["jn"] @ v1) for c in corners]
        self.pulled[:] = [n < 0.0 for n in normals]
        v_final, lam = self._ratchet(mass, v1)
        # energy ledger (the kernel's): work with the mean of the velocities around the kick
        mid = 0.5 * (v0 + v_final)
        w = {"hinge": 0.0, "stop": 0.0, "ground": 0.0, "friction": 0.0, "ratchet": 0.0,
             "body": 0.0}
        for k, dof in enumerate(self.hinge_dof):
            w["hinge"] += self.c_hinge * v1[dof] * mid[dof] * dt
            s = stops[k]
            if s["over"] > 0.0:
                w["stop"] += (s["cs"] * v1[dof] * mid[dof] * dt if s["ks"] > 0.0
                              else -self.kend * s["over"] * mid[dof] * dt)
            w["ratchet"] += -lam[k] * mid[dof]
        for c in contacts:
            if c["f_free"] > 0.0:
                vn_mid = float(c["jn"] @ mid)
                w["ground"] += (c["cg"] * float(c["jn"] @ v1) * vn_mid * dt if c["fk"] > 0.0
                                else c["f_free"] * vn_mid * dt)
        for c, fr in zip(contacts, friction, strict=True):
            w["friction"] += -(fr[0] * float(c["jt"] @ mid) + fr[1] * float(c["js"] @ mid)) * dt
        for c in corners:
            if c["dist"] < 0.0:
                vn_mid = float(c["jn"] @ mid)
                w["body"] += (c["cg"] * float(c["jn"] @ v1) * vn_mid * dt if c["fk"] > 0.0
                              else c["f_free"] * vn_mid * dt)
        d.qvel[:] = v_final
        mj.mj_integratePos(m, d.qpos, d.qvel, dt)  # MuJoCo's own position and quaternion update
        d.time += dt
        return {"normals": normals, "fn_total": sum(normals) + sum(corner_n), "work": w}

    def run(self, state0: np.ndarray, duration_s: float) -> dict:
        """Land from the exact planar touchdown state ``state0`` for ``duration_s``; returns the
        mapped planar states after every step, the out-of-plane motion, the three deflections and
        the metrics with the kernel's definitions."""
        t_wall = time.perf_counter()
        mj, m, d = self._mj, self.model, self.data
        p = self.params
        dt = self.dt
        mj.mj_resetData(m, d)
        self.set_planar_state(state0)
        self.pulled[:] = False
        mj.mj_forward(m, d)
        e0 = self.energy(half_step=False)
        d.qvel[:] -= 0.5 * dt * self.continuous_acceleration()  # the leapfrog's half kick
        mj.mj_forward(m, d)
        n_steps = max(1, int(round(duration_s / dt)))
        states = np.empty((n_steps + 1, PK.N_STATE))
        out_plane = np.empty((n_steps + 1, 6))
        phis = np.empty((n_steps + 1, 3))
        st, op = self.planar_state()
        states[0], out_plane[0] = st, op
        phis[0] = [d.qpos[a] for a in self.hinge_qpos]
        acc = initial_acc(p, state0, self.tables.array, self.row)
        rows = self.row[None, :]
        obs = np.empty((1, 8))
        for k in range(1, n_steps + 1):
            before = states[k - 1]
            PK.geometry_batch(before[None, :], rows, obs)
            _position_update(acc, before, obs[0])
            rec = self.step()
            st, op = self.planar_state()
            states[k], out_plane[k] = st, op
            phis[k] = [d.qpos[a] for a in self.hinge_qpos]
            _kick_update(acc, rec)
            _drift_update(acc, before, st, rec["fn_total"], obs[0, 0], p, dt)
        PK.geometry_batch(states[-1][None, :], rows, obs)
        _position_update(acc, states[-1], obs[0])
        e_now = self.energy(half_step=True)
        plastic = self.plastic()
        td = touchdown(p)
        const = landing_constants(p, state0, self.row, td.time_from_release_s)
        final = obs.copy()
        final[0, 2] = math.sqrt(final[0, 2])
        metrics = metrics_from_row(metrics_array(
            acc[None, :], const[None, :], np.array([e0]), np.array([e_now]), np.array([plastic]),
            final, states[-1][None, :])[0])
        return {"states": states, "out_of_plane": out_plane, "phi": phis, "metrics": metrics,
                "wall_s": time.perf_counter() - t_wall}


# ------------------------------------------- the kernel's metric definitions, step by step --
def _position_update(a: np.ndarray, st: np.ndarray, obs: np.ndarray) -> None:
    """planar_kernel._position_metrics on one lander's accumulator row (a Python port)."""
    A = PK.ACC
    n_c, speed2, d1, d2, margin, dmin = obs[0], obs[2], obs[3], obs[4], obs[5], obs[6]
    t = a[A.T]
    inverted = a[A.INVERTED] != 0.0
    phi1, phi2 = st[PK.STATE.PHI1], st[PK.STATE.PHI23]
    a[_NC] = n_c
    if inverted and n_c > a[A.N_MAX_POST]:
        a[A.N_MAX_POST] = n_c
    if inverted and (d1 > 0.0 or d2 > 0.0):
        a[A.LIFTOFF] = 1.0
    a[A.PHI1_MAX] = max(a[A.PHI1_MAX], phi1)
    a[A.PHI23_MAX] = max(a[A.PHI23_MAX], phi2)
    phi_end = _PHI_END[0]
    for phi, flag, when in ((phi1, A.BOTTOMED1, A.T_BOTTOM1), (phi2, A.BOTTOMED23, A.T_BOTTOM23)):
        if phi > phi_end and a[flag] == 0.0:
            a[flag], a[when] = 1.0, t
    a[A.N_MIN] = min(a[A.N_MIN], n_c)
    if dmin <= 0.0 and a[A.CRASHED] == 0.0:
        a[A.CRASHED], a[A.T_CRASH] = 1.0, t
    a[A.PITCH_MAX] = max(a[A.PITCH_MAX], abs(st[PK.STATE.PITCH]))
    a[A.PITCH_RATE_MAX] = max(a[A.PITCH_RATE_MAX], abs(st[PK.STATE.VPITCH]))
    a[A.MARGIN_MIN] = min(a[A.MARGIN_MIN], margin)
    if ((d1 < 0.0 or d2 < 0.0) and margin < 0.0 and margin < a[A.MARGIN_LAST]
            and a[A.TIPPED] == 0.0):
        a[A.TIPPED], a[A.T_TIP] = 1.0, t
    a[A.MARGIN_LAST] = margin
    if speed2 >= _SETTLE[0] ** 2 or abs(st[PK.STATE.VPITCH]) >= _SETTLE[1]:
        a[A.T_UNSETTLED] = t


def _kick_update(a: np.ndarray, rec: dict) -> None:
    A = PK.ACC
    w = rec["work"]
    a[A.W_HINGE] += w["hinge"]
    a[A.W_STOP] += w["stop"]
    a[A.W_GROUND] += w["ground"]
    a[A.W_FRICTION] += w["friction"]
    a[A.W_RATCHET] += w["ratchet"]
    a[A.W_BODY] += w["body"]
    n = rec["normals"]
    a[A.FN] = rec["fn_total"]
    a[A.PEAK_FN] = max(a[A.PEAK_FN], max(n))


def _drift_update(a, before, after, fn_total, n_c, params, dt) -> None:
    """planar_kernel._substep_drift's metrics (a Python port)."""
    A = PK.ACC
    al = params.slope_rad
    sa, ca = math.sin(al), math.cos(al)
    h = params.chassis_com_height_m
    cp, sp = math.cos(before[PK.STATE.PITCH]), math.sin(before[PK.STATE.PITCH])
    vx, vy, vp = before[PK.STATE.VX], before[PK.STATE.VY], before[PK.STATE.VPITCH]
    wx, wy, wp = after[PK.STATE.VX], after[PK.STATE.VY], after[PK.STATE.VPITCH]
    t = a[A.T]
    inverted = a[A.INVERTED] != 0.0
    ax, ay, alpha = (wx - vx) / dt, (wy - vy) / dt, (wp - vp) / dt
    om2 = vp * wp
    acx = ax - alpha * h * cp + om2 * h * sp
    acy = ay - alpha * h * sp - om2 * h * cp
    a_n = sa * acx + ca * acy
    a[A.ACC] = a_n
    a[A.PEAK_DEC] = max(a[A.PEAK_DEC], a_n)
    a[A.PEAK_ACC_MAG] = max(a[A.PEAK_ACC_MAG], math.hypot(acx, acy))
    if not inverted:
        a[A.PEAK_DEC_STROKE] = max(a[A.PEAK_DEC_STROKE], a_n)
    vn_start = sa * (vx - h * vp * cp) + ca * (vy - h * vp * sp)
    vn_end = sa * (wx - h * wp * cp) + ca * (wy - h * wp * sp)
    moving_down = vn_end < 0.0
    if not inverted:
        a[A.ED] += (-fn_total * 0.5 * (vn_start + vn_end) * dt if moving_down
                    else -fn_total * 0.5 * vn_start * dt)
    if not inverted and not moving_down:
        a[A.T_INV], a[A.N_INV], a[A.N_MAX_POST] = t, n_c, n_c
        a[A.INVERTED] = 1.0
    a[A.T] = t + dt


# the per-run constants the ported updates read (set by compare_case)
_PHI_END = [0.0]
_SETTLE = [0.0, 0.0]
_NC = PK.ACC.ACC  # a scratch slot the port overwrites each step (as the kernel's NC row)


# ---------------------------------------------------------------------- model check --
def check_model(params: PlanarLanderParams, n_states: int = 32, seed: int = 0) -> dict:
    """MuJoCo's 3D lander against the planar hand derivation at random symmetric states with
    the feet in the air: the mass matrix and the bias force (gravity and velocity terms)
    restricted to the symmetric motions, the feet's positions, and the out-of-plane parts of
    the 3D bias, which must vanish (the symmetric motions are an invariant set)."""
    mj = import_mujoco()
    lander = MujocoPlanarLander(params, 1e-5)
    m, d = lander.model, lander.data
    leg = params.leg
    rng = np.random.default_rng(seed)
    t_map = np.zeros((m.nv, 5))  # 3D velocity = T planar velocity
    t_map[0, 0] = 1.0
    t_map[2, 1] = 1.0
    t_map[4, 2] = -1.0
    t_map[lander.hinge_dof[0], 3] = 1.0
    t_map[lander.hinge_dof[1], 4] = t_map[lander.hinge_dof[2], 4] = 1.0
    worst = dict.fromkeys(("mass_matrix", "bias_force", "feet_m", "out_of_plane_bias"), 0.0)
    for _ in range(n_states):
        st = np.zeros(PK.N_STATE)
        st[:5] = [rng.normal(0, 0.3), 1.0 + rng.uniform(0, 1), rng.uniform(-0.8, 0.8),
                  rng.uniform(-0.2, leg.stroke_angle_rad), rng.uniform(-0.2, leg.stroke_angle_rad)]
        st[5:10] = rng.normal(0.0, [1.0, 2.0, 3.0, 20.0, 20.0])
        lander.set_planar_state(st)
        mj.mj_forward(m, d)
        full = lander._mass_matrix()
        m_red = t_map.T @ full @ t_map
        b_red = t_map.T @ d.qfrc_bias
        cp, sp, c1, s1, c2, s2 = PK._trig(st, lander.row)
        cst = PK._constants(lander.row)
        (mc, ml, a, jq, iax, ic, h, rh, s, mt, g) = cst[:11]
        geo = PK._geometry(st[0], st[1], cp, sp, c1, s1, c2, s2, ml, mc, a, jq, iax, ic, h, rh,
                           s, mt, 0.0, 1.0)
        mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2 = geo[:9]
        jj = ml * a * a + jq
        ours_m = np.array([[mt, 0, mxp, mx1, mx2], [0, mt, myp, my1, my2],
                           [mxp, myp, mpp, mp1, mp2], [mx1, my1, mp1, jj, 0],
                           [mx2, my2, mp2, 0, 2 * jj]])
        hx, hy, hp, h1, h2 = PK._bias(cp, sp, c1, s1, c2, s2, st[7], st[8], st[9], *geo[20:29],
                                      ml, mc, a, h, rh)
        ours_b = np.array([hx, hy, hp, h1, h2]) + g * ours_m[1]  # h - Q_grav
        worst["mass_matrix"] = max(worst["mass_matrix"],
                                   float(np.abs(m_red - ours_m).max() / np.abs(ours_m).max()))
        worst["bias_force"] = max(worst["bias_force"],
                                  float(np.abs(b_red - ours_b).max() / np.abs(ours_b).max()))
        fx1, fy1, fx2, fy2 = geo[29:33]
        p1 = d.site_xpos[lander.feet[0]]
        p2 = d.site_xpos[lander.feet[1]]
        p3 = d.site_xpos[lander.feet[2]]
        rho2 = rh + s * c2
        worst["feet_m"] = max(worst["feet_m"], float(max(
            abs(p1[0] - fx1), abs(p1[2] - fy1), abs(p1[1]), abs(p2[0] - fx2), abs(p2[2] - fy2),
            abs(p3[0] - fx2), abs(p3[2] - fy2), abs(p2[1] + _SQ3 * rho2),
            abs(p3[1] - _SQ3 * rho2))))
        off = np.array([d.qfrc_bias[1], d.qfrc_bias[3], d.qfrc_bias[5],
                        d.qfrc_bias[lander.hinge_dof[1]] - d.qfrc_bias[lander.hinge_dof[2]]])
        worst["out_of_plane_bias"] = max(worst["out_of_plane_bias"],
                                         float(np.abs(off).max() / np.abs(ours_b).max()))
    return {f"max_rel_{k}_diff" if k != "feet_m" and k != "out_of_plane_bias" else
            ("max_feet_position_diff_m" if k == "feet_m" else "max_rel_out_of_plane_bias"): v
            for k, v in worst.items()}


# ------------------------------------------------------------------------ comparison --
@dataclass(frozen=True)
class Case:
    """One landing compared between the planar kernel and the 3D MuJoCo lander."""

    spring: str = "vrd"
    slope_deg: float = 0.0
    horizontal_velocity_m_s: float = 0.0
    pitch_deg: float = 0.0
    pitch_rate_deg_s: float = 0.0
    friction: float = 0.0
    ratchet: bool = False
    soil: str = "paper"
    drop_height_m: float = 0.3

    def params(self) -> PlanarLanderParams:
        return PlanarLanderParams(
            slope_deg=self.slope_deg,
            touchdown_horizontal_velocity_m_s=self.horizontal_velocity_m_s,
            touchdown_pitch_deg=self.pitch_deg, touchdown_pitch_rate_deg_s=self.pitch_rate_deg_s,
            soil_model=self.soil).with_leg(spring_model=self.spring, ground_friction=self.friction,
                                           drop_height_m=self.drop_height_m)

    def label(self) -> str:
        return (f"{self.spring} a={self.slope_deg:g} vx={self.horizontal_velocity_m_s:g} "
                f"pitch={self.pitch_deg:g} rate={self.pitch_rate_deg_s:g} mu={self.friction:g}"
                f"{' ratchet' if self.ratchet else ''}{' plastic' if self.soil != 'paper' else ''}"
                f" H={self.drop_height_m:g}")


@dataclass
class CaseResult:
    case: Case
    traj_diff: dict[str, float]
    metric_diff: dict[str, float]
    flags_agree: bool
    out_of_plane: dict[str, float]
    ours: PlanarMetrics
    theirs: PlanarMetrics
    wall_mujoco_s: float
    history: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    ground_phase_s: float = math.nan  # the window of the bounds: touchdown to the liftoff
    traj_diff_full: dict[str, float] = field(default_factory=dict)  # over the whole run
    out_of_plane_full: dict[str, float] = field(default_factory=dict)
    out_of_plane_growth_per_s: float = math.nan  # in flight, after the ground phase

    @property
    def max_rel_traj_diff(self) -> float:
        return max(self.traj_diff.values())

    @property
    def max_rel_metric_diff(self) -> float:
        return max(self.metric_diff.values())

    @property
    def worst_metric(self) -> str:
        return max(self.metric_diff, key=self.metric_diff.__getitem__)

    @property
    def max_out_of_plane(self) -> float:
        return max(self.out_of_plane.values())

    @property
    def passed(self) -> bool:
        return (self.max_rel_traj_diff < BOUND_TRAJECTORY
                and self.max_rel_metric_diff < BOUND_METRIC and self.flags_agree
                and self.max_out_of_plane < BOUND_OUT_OF_PLANE)

    def to_dict(self) -> dict[str, Any]:
        c = self.case
        return {
            "spring": c.spring, "slope_deg": c.slope_deg,
            "horizontal_velocity_m_s": c.horizontal_velocity_m_s, "pitch_deg": c.pitch_deg,
            "pitch_rate_deg_s": c.pitch_rate_deg_s, "friction": c.friction, "ratchet": c.ratchet,
            "soil": c.soil, "drop_height_m": c.drop_height_m,
            "max_rel_traj_diff": self.max_rel_traj_diff,
            "max_rel_metric_diff": self.max_rel_metric_diff, "worst_metric": self.worst_metric,
            "max_out_of_plane": self.max_out_of_plane, "passed": self.passed,
            "traj_diff": self.traj_diff, "metric_diff": self.metric_diff,
            "out_of_plane": self.out_of_plane, "flags_agree": self.flags_agree,
            "ground_phase_s": self.ground_phase_s,
            "max_rel_traj_diff_whole_run": max(self.traj_diff_full.values()),
            "max_out_of_plane_whole_run": max(self.out_of_plane_full.values()),
            "out_of_plane_growth_per_s": self.out_of_plane_growth_per_s,
            "tipped_over": self.ours.tipped_over, "crashed": self.ours.crashed,
            "bottomed_out": self.ours.bottomed_out,
            "metrics_kernel": {k: getattr(self.ours, k) for k in COMPARED_METRICS},
            "metrics_mujoco": {k: getattr(self.theirs, k) for k in COMPARED_METRICS},
            "energy_balance_error_kernel_J": self.ours.energy_balance_error,
            "energy_balance_error_mujoco_J": self.theirs.energy_balance_error,
        }


def compare_case(case: Case, dt: float = DEFAULT_PLANAR_SIM_DT, duration_s: float = 0.25,
                 keep_history: bool = False) -> CaseResult:
    """Land ``case`` with the planar kernel and with the 3D MuJoCo lander (same step ``dt``,
    same touchdown state) and compare: trajectories every step (positions over the largest
    position range, angles, the pitch and all three legs' deflections, over the largest angle
    range), the metrics over the whole run (relative), and the 3D lander's motion out of the
    plane (absolute). The bounds hold over the ground phase (touchdown to the liftoff): in
    flight the symmetric motion of the two-sided preloads is unstable (docs/planar_model.md §10,
    docs/crossval_planar.md), so round-off grows there; the whole run is reported too, with the
    growth rate of the out-of-plane motion."""
    params = case.params()
    ours = simulate_planar_landing(params, sim_dt=dt, duration_s=duration_s, record_every=1,
                                   ratchet=case.ratchet)
    _PHI_END[0] = params.leg.stroke_angle_rad
    _SETTLE[:] = [params.settle_speed_m_s, params.settle_pitch_rate_rad_s]
    lander = MujocoPlanarLander(params, dt, ratchet=case.ratchet)
    theirs = lander.run(ours.touchdown.state, duration_s)
    s, r = ours.states, theirs["states"]
    if s.shape != r.shape:
        raise RuntimeError("the two models' step grids do not line up")
    end = _ground_phase_end(s, ours)
    phi = theirs["phi"]
    pitch_r = np.unwrap(r[:, PK.STATE.PITCH])

    def traj_diff(stop: int) -> dict[str, float]:
        ss, rr, pp = s[:stop], r[:stop], phi[:stop]
        pos_range = max(np.ptp(ss[:, PK.STATE.X]), np.ptp(ss[:, PK.STATE.Y]))
        ang_range = max(np.ptp(ss[:, c]) for c in (PK.STATE.PITCH, PK.STATE.PHI1, PK.STATE.PHI23))
        return {
            "x": float(np.abs(rr[:, PK.STATE.X] - ss[:, PK.STATE.X]).max() / pos_range),
            "y": float(np.abs(rr[:, PK.STATE.Y] - ss[:, PK.STATE.Y]).max() / pos_range),
            "pitch": float(np.abs(pitch_r[:stop] - ss[:, PK.STATE.PITCH]).max() / ang_range),
            "phi1": float(np.abs(pp[:, 0] - ss[:, PK.STATE.PHI1]).max() / ang_range),
            "phi2": float(np.abs(pp[:, 1] - ss[:, PK.STATE.PHI23]).max() / ang_range),
            "phi3": float(np.abs(pp[:, 2] - ss[:, PK.STATE.PHI23]).max() / ang_range),
        }

    traj = traj_diff(end)
    traj_full = traj_diff(len(s))
    pos_range = max(np.ptp(s[:, PK.STATE.X]), np.ptp(s[:, PK.STATE.Y]))
    metric = {}
    for name in COMPARED_METRICS:
        a, b = float(getattr(ours.metrics, name)), float(getattr(theirs["metrics"], name))
        if math.isnan(a) and math.isnan(b):
            metric[name] = 0.0
            continue
        # relative, with a floor where a quantity can be round-off in both: a level landing's
        # pitch (1 deg) and pitch rate (10 deg/s) grow from round-off in flight, where the
        # symmetric motion is unstable; a slide that does not happen (the landing's size)
        floor = {"max_pitch": math.radians(1.0), "max_pitch_rate": math.radians(10.0),
                 "slide_distance": pos_range}
        metric[name] = abs(b - a) / max(abs(a), floor.get(name, 1e-12))
    flags = all(getattr(ours.metrics, f) == getattr(theirs["metrics"], f) for f in COMPARED_FLAGS)
    # out of the plane: positions [m] and angles [rad] as they are, velocities relative to the
    # landing's own (the speed of O, the largest of the pitch and leg rates)
    op = theirs["out_of_plane"].copy()
    speed = max(float(np.hypot(s[:, PK.STATE.VX], s[:, PK.STATE.VY]).max()), 1e-12)
    rate = max(float(np.abs(s[:, PK.STATE.VPITCH : PK.STATE.VPHI23 + 1]).max()), 1e-12)
    op[:, 1] /= speed
    op[:, 3] /= rate
    op[:, 5] /= rate
    names = ("sideways_m", "sideways_velocity_rel", "tilt_rad", "off_axis_rate_rel",
             "leg2_minus_leg3_rad", "leg2_minus_leg3_rate_rel")
    out_of_plane = {n: float(op[:end, k].max()) for k, n in enumerate(names)}
    out_full = {n: float(op[:, k].max()) for k, n in enumerate(names)}
    growth = _growth_rate(ours.time, op.max(axis=1), end)
    history = {}
    if keep_history:
        history = {"t": ours.time, "kernel": s, "mujoco": r, "phi_mujoco": phi,
                   "out_of_plane": op}
    return CaseResult(case, traj, metric, flags, out_of_plane, ours.metrics, theirs["metrics"],
                      theirs["wall_s"], history, ground_phase_s=float(ours.time[end - 1]),
                      traj_diff_full=traj_full, out_of_plane_full=out_full,
                      out_of_plane_growth_per_s=growth)


def _ground_phase_end(states: np.ndarray, run) -> int:
    """One past the last step of the ground phase: touchdown until, after the inversion point,
    every foot is off the ground (the whole run when that never happens)."""
    rows = np.broadcast_to(pack_planar(run.params, TableSet()), (len(states), PK.N_PARAMS)).copy()
    obs = np.empty((len(states), 8))
    PK.geometry_batch(states, rows, obs)
    inv = run.metrics.deceleration_time
    if not math.isfinite(inv):
        return len(states)
    after = (run.time > inv) & (obs[:, 3] > 0.0) & (obs[:, 4] > 0.0)
    hit = np.flatnonzero(after)
    return int(hit[0]) if hit.size else len(states)


def _growth_rate(t: np.ndarray, size: np.ndarray, start: int) -> float:
    """The exponential growth rate [1/s] of the out-of-plane motion after the ground phase, where
    it has risen above round-off (nan when it does not)."""
    window = (np.arange(len(t)) >= start) & (size > 1e-11) & (size < 1e-4)
    if window.sum() < 10:
        return math.nan
    return float(np.polyfit(t[window], np.log(size[window]), 1)[0])


def default_cases() -> list[Case]:
    """Every spring model on ten touchdowns: flat and level; slopes of 5 to 20 deg both ways
    (the 1-2 and 2-1 modes); horizontal velocities up to 1 m/s both ways; pitch up to +-10 deg;
    pitch rates; friction 0, 0.3 and 0.6; ratchets; and the plastic soil (50 cases)."""
    touchdowns = [
        dict(),
        dict(slope_deg=10.0, horizontal_velocity_m_s=0.5, pitch_deg=5.0, pitch_rate_deg_s=20.0,
             friction=0.3),
        dict(slope_deg=-15.0, horizontal_velocity_m_s=-0.8, pitch_deg=-5.0,
             pitch_rate_deg_s=-20.0, friction=0.6),
        dict(slope_deg=20.0, horizontal_velocity_m_s=1.0, friction=0.3, ratchet=True),
        dict(slope_deg=-20.0, pitch_deg=10.0, friction=0.0),
        dict(slope_deg=5.0, horizontal_velocity_m_s=-1.0, pitch_deg=-10.0, pitch_rate_deg_s=30.0,
             friction=0.6, ratchet=True),
        dict(horizontal_velocity_m_s=0.3, pitch_deg=3.0, pitch_rate_deg_s=10.0, friction=0.3,
             ratchet=True),
        dict(slope_deg=-8.0, horizontal_velocity_m_s=0.6, pitch_rate_deg_s=-10.0, friction=0.0),
        dict(slope_deg=15.0, horizontal_velocity_m_s=-0.4, pitch_deg=-3.0, friction=0.6,
             soil="plastic"),
        dict(slope_deg=-5.0, horizontal_velocity_m_s=-1.0, friction=0.3, drop_height_m=0.5),
    ]
    return [Case(spring=s, **t) for s in SPRING_MODELS for t in touchdowns]


def quick_cases() -> list[Case]:
    """Two landings that between them exercise every force: a sliding, pitching, turning landing
    with friction on a slope, and a ratcheted one on the plastic soil."""
    return [Case(slope_deg=10.0, horizontal_velocity_m_s=0.5, pitch_deg=5.0,
                 pitch_rate_deg_s=20.0, friction=0.3),
            Case(spring="linear", slope_deg=-12.0, horizontal_velocity_m_s=-0.6, friction=0.6,
                 ratchet=True, soil="plastic")]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.crossval_planar",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/crossval_planar"))
    parser.add_argument("--json", action="store_true", help="print one JSON object only")
    parser.add_argument("--dt", type=float, default=DEFAULT_PLANAR_SIM_DT,
                        help="step of both models [s]")
    parser.add_argument("--duration", type=float, default=0.25,
                        help="time after touchdown [s] (default 0.25: the landing phase)")
    parser.add_argument("--quick", action="store_true", help="only the two landings of the test")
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
    model_check = check_model(PlanarLanderParams())
    cases = quick_cases() if args.quick else default_cases()
    results = [compare_case(c, dt=args.dt, duration_s=args.duration) for c in cases]
    payload = json_safe({
        "cases": [r.to_dict() for r in results],
        "settings": {"dt_s": args.dt, "duration_s": args.duration,
                     "bound_traj": BOUND_TRAJECTORY, "bound_metric": BOUND_METRIC,
                     "bound_out_of_plane": BOUND_OUT_OF_PLANE},
        "model_check": model_check,
        "summary": {
            "cases": len(results), "passed": sum(r.passed for r in results),
            "max_rel_traj_diff": max(r.max_rel_traj_diff for r in results),
            "max_rel_metric_diff": max(r.max_rel_metric_diff for r in results),
            "max_out_of_plane": max(r.max_out_of_plane for r in results),
            "max_rel_traj_diff_whole_run": max(max(r.traj_diff_full.values()) for r in results),
            "max_out_of_plane_whole_run": max(max(r.out_of_plane_full.values())
                                              for r in results),
        },
    })
    args.out.mkdir(parents=True, exist_ok=True)
    tmp = args.out / "crossval_planar.json.tmp"
    tmp.write_text(json.dumps(payload, indent=1, allow_nan=False))
    tmp.replace(args.out / "crossval_planar.json")
    ok = all(r.passed for r in results)
    if args.json:
        print(json.dumps(payload, allow_nan=False))
        return 0 if ok else 1
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    console = Console(width=260)
    table = Table(title=f"planar kernel vs the 3D lander in MuJoCo (dt = {args.dt:g} s, "
                        f"{args.duration:g} s after touchdown; bounds: trajectories "
                        f"{BOUND_TRAJECTORY:g}, metrics {BOUND_METRIC:g}, out of plane "
                        f"{BOUND_OUT_OF_PLANE:g})")
    for col in ("case", "outcome", "ground [s]", "traj", "metric", "worst metric",
                "out of plane", "whole run: traj", "out of plane", "growth [1/s]", "ok"):
        table.add_column(col, no_wrap=True)
    for r in results:
        m = r.ours
        outcome = ", ".join(n for n, on in (("tip", m.tipped_over), ("crash", m.crashed),
                                            ("bottom", m.bottomed_out)) if on) or "landed"
        growth = r.out_of_plane_growth_per_s
        table.add_row(r.case.label(), outcome, f"{r.ground_phase_s:.3f}",
                      f"{r.max_rel_traj_diff:.1e}", f"{r.max_rel_metric_diff:.1e}",
                      r.worst_metric, f"{r.max_out_of_plane:.1e}",
                      f"{max(r.traj_diff_full.values()):.1e}",
                      f"{max(r.out_of_plane_full.values()):.1e}",
                      "" if math.isnan(growth) else f"{growth:.0f}",
                      "yes" if r.passed else "[bold red]no[/]")
    console.print(table)
    console.print("model check (MuJoCo 3D vs the planar hand derivation): "
                  + ", ".join(f"{k} {v:.1e}" for k, v in model_check.items()))
    s = payload["summary"]
    console.print(f"{s['passed']}/{s['cases']} within the bounds; over the ground phase the "
                  f"largest trajectory difference {s['max_rel_traj_diff']:.2e}, out-of-plane "
                  f"motion {s['max_out_of_plane']:.2e}; over the whole runs: metrics "
                  f"{s['max_rel_metric_diff']:.2e}, trajectories "
                  f"{s['max_rel_traj_diff_whole_run']:.2e}, out-of-plane motion "
                  f"{s['max_out_of_plane_whole_run']:.2e}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

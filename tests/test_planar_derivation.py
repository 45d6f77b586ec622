"""The hand-derived planar dynamics (planar_kernel) against sympy's derivation from 3D
kinematics."""

import math

import numpy as np
import pytest

from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics import planar_derivation as D
from vrd_gym.physics import planar_kernel as PK
from vrd_gym.physics.model import TableSet
from vrd_gym.physics.planar_model import controls_row, pack_planar

sympy = pytest.importorskip("sympy")


def _hand(params: PlanarLanderParams, q, u, alpha):
    """Mass matrix, h, gravity and the feet's Jacobians from the kernel's hand-written code."""
    leg = params.leg
    mc, ml, a = params.chassis_mass_kg, leg.leg_mass_kg, leg.leg_com_distance_m
    jq, iax, ic = leg.leg_inertia_about_com_kgm2, params.leg_axial_inertia_kgm2, \
        params.chassis_pitch_inertia
    h, rh, s, mt = params.chassis_com_height_m, params.hinge_radius_m, leg.leg_length_m, \
        params.total_mass_kg
    th0 = leg.rest_angle_rad
    cp, sp = math.cos(q[2]), math.sin(q[2])
    c1, s1 = math.cos(th0 + q[3]), math.sin(th0 + q[3])
    c2, s2 = math.cos(th0 + q[4]), math.sin(th0 + q[4])
    sa, ca = math.sin(alpha), math.cos(alpha)
    geo = PK._geometry(q[0], q[1], cp, sp, c1, s1, c2, s2, ml, mc, a, jq, iax, ic, h, rh, s, mt,
                       sa, ca)
    (mxp, myp, mpp, mx1, my1, mp1, mx2, my2, mp2, d1, d2, jnp1, jnt1, jnp2, jnt2, jtp1, jtt1,
     jtp2, jtt2, jz2, xi1, eta1, xi2, eta2, px1, py1, px2, py2, beta2) = geo[:29]
    jj = ml * a * a + jq
    mass = np.array([
        [mt, 0.0, mxp, mx1, mx2],
        [0.0, mt, myp, my1, my2],
        [mxp, myp, mpp, mp1, mp2],
        [mx1, my1, mp1, jj, 0.0],
        [mx2, my2, mp2, 0.0, 2 * jj],
    ])
    bias = np.array(PK._bias(cp, sp, c1, s1, c2, s2, u[2], u[3], u[4], xi1, eta1, xi2, eta2,
                             px1, py1, px2, py2, beta2, ml, mc, a, h, rh))
    gravity = -leg.gravity_m_s2 * mass[1]
    jn = np.array([[sa, ca, jnp1, jnt1, 0.0], [sa, ca, jnp2, 0.0, jnt2]])
    jt = np.array([[ca, -sa, jtp1, jtt1, 0.0], [ca, -sa, jtp2, 0.0, jtt2]])
    return mass, bias, gravity, np.array([d1, d2]), jn, jt, jz2


def _symbolic(params: PlanarLanderParams, q, u):
    leg = params.leg
    values = dict(m_c=params.chassis_mass_kg, m_l=leg.leg_mass_kg, a=leg.leg_com_distance_m,
                  s=leg.leg_length_m, r_h=params.hinge_radius_m, h=params.chassis_com_height_m,
                  I_c=params.chassis_pitch_inertia, I_Q=leg.leg_inertia_about_com_kgm2,
                  I_ax=params.leg_axial_inertia_kgm2, g=leg.gravity_m_s2,
                  theta_0=leg.rest_angle_rad)
    args = (tuple(q), tuple(u), tuple(values[k] for k in D.SYMBOLS))
    mass_f, bias_f, grav_f, feet_f, jac_f = D.lambdified()
    return (np.array(mass_f(*args), float), np.array(bias_f(*args), float).ravel(),
            np.array(grav_f(*args), float).ravel(), np.array(feet_f(*args), float),
            [np.array(j(*args), float) for j in jac_f])


PARAMS = [
    PlanarLanderParams(),
    PlanarLanderParams(hinge_radius_m=0.11, chassis_com_height_m=-0.02,
                       chassis_pitch_inertia_kgm2=4e-3, leg_axial_inertia_kgm2=3e-5).with_leg(
        leg_mass_kg=0.05, leg_mass_position=0.3, leg_inertia_kgm2=2e-4),
]


@pytest.mark.parametrize("params", PARAMS, ids=["defaults", "heavy-leg-low-com"])
def test_hand_derivation_matches_sympy(params):
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = np.array([rng.normal(0, 0.3), rng.uniform(0.1, 0.5), rng.uniform(-0.6, 0.6),
                      rng.uniform(-0.2, 0.8), rng.uniform(-0.2, 0.8)])
        u = rng.normal(0.0, [1.0, 2.0, 3.0, 20.0, 20.0])
        alpha = rng.uniform(-0.5, 0.5)
        mass, bias, gravity, dist, jn, jt, jz2 = _hand(params, q, u, alpha)
        s_mass, s_bias, s_grav, s_feet, s_jac = _symbolic(params, q, u)
        scale = np.abs(s_mass).max()
        assert np.abs(mass - s_mass).max() < 1e-12 * scale
        assert np.abs(bias - s_bias).max() < 1e-12 * max(np.abs(s_bias).max(), 1e-9)
        assert np.abs(gravity - s_grav).max() < 1e-12 * np.abs(s_grav).max()
        n = np.array([math.sin(alpha), math.cos(alpha), 0.0])
        t = np.array([math.cos(alpha), -math.sin(alpha), 0.0])
        z = np.array([0.0, 0.0, 1.0])
        # feet 2 and 3 are mirror images: the same in the plane, opposite out of it
        assert np.allclose(s_feet[1, :2], s_feet[2, :2], rtol=0, atol=1e-15)
        assert s_feet[1, 2] == pytest.approx(-s_feet[2, 2], abs=1e-15)
        assert s_feet[0, 2] == pytest.approx(0.0, abs=1e-15)
        for k in range(2):
            assert n @ s_feet[k] == pytest.approx(dist[k], abs=1e-14)
            assert np.abs(n @ s_jac[k] - jn[k]).max() < 1e-14
            assert np.abs(t @ s_jac[k] - jt[k]).max() < 1e-14
        assert np.abs(z @ s_jac[0]).max() < 1e-15  # foot 1 never leaves the plane
        expected_z = np.array([0, 0, 0, 0, jz2])
        assert np.abs(z @ s_jac[1] - expected_z).max() < 1e-14
        assert np.abs(z @ s_jac[2] + expected_z).max() < 1e-14


def test_continuous_accelerations_solve_lagranges_equations():
    """The kernel's q'' of a free flight (no contact) satisfies M q'' + h = G + Q_springs."""
    params = PARAMS[1].replace(slope_deg=0.0)
    tables = TableSet()
    row = pack_planar(params, tables)
    controls = controls_row(0.0, 0.0, False, False)
    rng = np.random.default_rng(2)
    st = np.zeros(PK.N_STATE)
    st[:5] = [0.1, 2.0, 0.3, 0.2, 0.4]  # far above the ground
    st[5:10] = rng.normal(0, [1, 1, 2, 10, 10])
    out = np.zeros((1, 11))
    PK.accelerations_batch(st[None, :], row[None, :], tables.array, controls[None, :], 1.0, out)
    s_mass, s_bias, s_grav, _, _ = _symbolic(params, st[:5], st[5:10])
    springs = np.zeros(5)
    springs[3] = -K.spring_torque(st[3], row, tables.array)[0]
    springs[4] = -2 * K.spring_torque(st[4], row, tables.array)[0]
    residual = s_mass @ out[0, :5] + s_bias - s_grav - springs
    assert np.abs(residual).max() < 1e-11 * np.abs(s_grav).max()

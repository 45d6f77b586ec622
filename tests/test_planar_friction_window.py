"""The friction window of the planar domains (docs/planar_env.md, "The friction window").

A hinged VRD leg strokes only while its foot can slide outward: a foot that sticks makes the
leg a strut (the wedge of docs/model.md §10). On a slope the uphill leg stands steeper to the
ground's normal and locks at a lower friction, about cot(|theta_0| + |alpha|), while the lander
needs mu >= tan|alpha| to stand. The sloped domains draw their foot friction inside that
window at the design slope; these tests check the bound and the simulated landings at its ends.
"""

from __future__ import annotations

import math

from vrd_gym.envs.planar import PLANAR_DOMAINS, SKID_FRICTION, SLOPE_DESIGN_LIMIT_DEG
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.simulation_planar import simulate_planar_batch


def test_the_skid_friction_lies_inside_the_window_of_the_design_slope():
    p = PlanarLanderParams()
    alpha = math.radians(SLOPE_DESIGN_LIMIT_DEG)
    stand = math.tan(alpha)
    lock = 1.0 / math.tan(abs(p.leg.rest_angle_rad) + alpha)  # the massless wedge's bound
    low, high = SKID_FRICTION
    assert stand < low < high < lock
    # the window closes at (90 deg - |theta_0|) / 2, above the design slope
    assert SLOPE_DESIGN_LIMIT_DEG < math.degrees(0.5 * (0.5 * math.pi - abs(p.leg.rest_angle_rad)))
    for name in ("slopes", "lunar", "small-body"):
        assert PLANAR_DOMAINS[name]["ground_friction"] == SKID_FRICTION
        assert PLANAR_DOMAINS[name]["slope_deg"] == (-SLOPE_DESIGN_LIMIT_DEG,
                                                     SLOPE_DESIGN_LIMIT_DEG)


def _landings(frictions):
    params = [PlanarLanderParams().replace(slope_deg=a).with_leg(ground_friction=mu)
              for a in (-SLOPE_DESIGN_LIMIT_DEG, SLOPE_DESIGN_LIMIT_DEG) for mu in frictions]
    return params, simulate_planar_batch(params, duration_s=1.0, ratchet=True)


def test_inside_the_window_the_legs_stroke_and_the_lander_stands():
    params, metrics = _landings(SKID_FRICTION)
    for p, m in zip(params, metrics, strict=True):
        assert not (m.tipped_over or m.crashed), (p.slope_deg, p.leg.ground_friction)
        assert m.max_deflection_leg1 > 0.2 and m.max_deflection_legs23 > 0.2


def test_above_the_window_the_uphill_leg_locks_and_the_lander_tumbles():
    params, metrics = _landings((0.5,))
    for p, m in zip(params, metrics, strict=True):
        uphill = m.max_deflection_leg1 if p.slope_deg < 0 else m.max_deflection_legs23
        assert uphill < 0.05, (p.slope_deg, uphill)
        assert m.tipped_over or m.crashed

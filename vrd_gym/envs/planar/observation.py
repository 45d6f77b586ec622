"""The planar lander's observation channels, by name (an :class:`~vrd_gym.envs.ObservationLayout`).

The single definition of the channels of ``vrd_gym/VRDPlanarLander-v0``: the scales the compiled
step (``planar._step``) divides by, the order it writes, and the privileged channels of
``observe_params``. The table in ``VRDPlanarLanderEnv``'s docstring is this list.
"""

from __future__ import annotations

from ..observation import OBS_BOUND, Channel, ObservationLayout

__all__ = [
    "ACCEL_SCALE_M_S2",
    "HEIGHT_SCALE_M",
    "LEG_RATE_SCALE_RAD_S",
    "N_BASE_OBS",
    "N_PARAM_OBS",
    "OBS_BOUND",
    "PARAM_CHANNELS",
    "PITCH_RATE_SCALE_RAD_S",
    "PITCH_SCALE_RAD",
    "TIME_SCALE_S",
    "planar_observation_layout",
]

#: Scales of the sensor channels (observation = value / scale), chosen so that a landing's
#: values stay within a few units: 100 m/s^2 (10 g), 5 rad/s, 0.5 rad, 0.25 m (a leg length),
#: 50 rad/s (the leg's rate at touchdown is about v / (s cos theta_0) = 14 rad/s), 1 s.
ACCEL_SCALE_M_S2 = 100.0
PITCH_RATE_SCALE_RAD_S = 5.0
PITCH_SCALE_RAD = 0.5
HEIGHT_SCALE_M = 0.25
LEG_RATE_SCALE_RAD_S = 50.0
TIME_SCALE_S = 1.0

#: The privileged channels (``observe_params=True``): a parameter (the channel's name, a field
#: of LanderParams or PlanarLanderParams, read with the flat names), its scale, unit and
#: meaning. Slope and horizontal velocity are signed ([-10, 10]); the others lie in [0, 10].
PARAM_CHANNELS: tuple[tuple[str, float, str, str], ...] = (
    ("lander_mass_kg", 1.0, "kg", "chassis mass m"),
    ("gravity_m_s2", 9.81, "m/s^2", "gravity"),
    ("ground_stiffness_N_per_m", 4000.0, "N/m", "ground stiffness"),
    ("ground_friction", 1.0, "", "ground friction coefficient"),
    ("touchdown_speed_m_s", 5.0, "m/s", "vertical touchdown speed"),
    ("slope_deg", 30.0, "deg", "ground slope (> 0 falls towards leg 1)"),
    ("touchdown_horizontal_velocity_m_s", 1.0, "m/s", "horizontal touchdown velocity"),
)
_SIGNED = {"slope_deg", "touchdown_horizontal_velocity_m_s"}


def _base_channels(c_max: float) -> tuple[Channel, ...]:
    b = OBS_BOUND
    return (
        Channel("accel_x_m_s2", ACCEL_SCALE_M_S2, "m/s^2", -b, b,
                "IMU accelerometer, body x axis (towards leg 1): specific force of the chassis "
                "CoM, mean over the last step", sensor=True),
        Channel("accel_y_m_s2", ACCEL_SCALE_M_S2, "m/s^2", -b, b,
                "IMU accelerometer, body y axis (the lander's up): specific force, mean over the "
                "last step (+g at rest on level ground)", sensor=True),
        Channel("pitch_rate_rad_s", PITCH_RATE_SCALE_RAD_S, "rad/s", -b, b,
                "IMU gyro: pitch rate (> 0 lifts leg 1)", sensor=True),
        Channel("pitch_rad", PITCH_SCALE_RAD, "rad", -b, b,
                "pitch to the horizontal (> 0 lifts leg 1)", sensor=True),
        Channel("altitude_m", HEIGHT_SCALE_M, "m", -b, b,
                "altimeter: height of the hinge plane's centre above the ground, vertically",
                sensor=True),
        Channel("leg1_deflection_fraction", 1.0, "", -b, b,
                "leg 1's deflection from its rest angle, in full stroke angles", sensor=True),
        Channel("legs23_deflection_fraction", 1.0, "", -b, b,
                "legs 2-3's deflection, in full stroke angles", sensor=True),
        Channel("leg1_rate_rad_s", LEG_RATE_SCALE_RAD_S, "rad/s", -b, b,
                "leg 1's deflection rate", sensor=True),
        Channel("legs23_rate_rad_s", LEG_RATE_SCALE_RAD_S, "rad/s", -b, b,
                "legs 2-3's deflection rate", sensor=True),
        Channel("leg1_contact", 1.0, "", 0.0, 1.0, "foot 1 presses the ground (0 or 1)"),
        Channel("legs23_contact", 1.0, "", 0.0, 1.0, "feet 2-3 press the ground (0 or 1)"),
        Channel("leg1_ratchet", 1.0, "", 0.0, 1.0,
                "leg 1's ratchet pawl engaged during the last step (0 or 1)"),
        Channel("legs23_ratchet", 1.0, "", 0.0, 1.0,
                "legs 2-3's ratchet pawls engaged during the last step (0 or 1)"),
        Channel("leg1_damping_Nms_per_rad", c_max, "N m s/rad", 0.0, b,
                "leg 1's commanded damping in force (after the damper's lag; the passive "
                "damping not included), mean over the last step"),
        Channel("legs23_damping_Nms_per_rad", c_max, "N m s/rad", 0.0, b,
                "legs 2-3's commanded damping in force"),
        Channel("time_s", TIME_SCALE_S, "s", 0.0, b, "time since the first foot contact"),
    )


#: Channels of the base observation, and the privileged ones appended with observe_params.
N_BASE_OBS = len(_base_channels(1.0))
N_PARAM_OBS = len(PARAM_CHANNELS)


def planar_observation_layout(c_max: float, observe_params: bool = False) -> ObservationLayout:
    """The layout of ``vrd_gym/VRDPlanarLander-v0``'s observation: the sixteen sensor channels
    (the damping channels scaled by ``c_max`` [N m s/rad]) and, with ``observe_params``, the
    seven privileged parameters (:data:`PARAM_CHANNELS`)."""
    chans = list(_base_channels(float(c_max)))
    if observe_params:
        chans += [Channel(name, scale, unit, -OBS_BOUND if name in _SIGNED else 0.0, OBS_BOUND,
                          description + " (privileged)")
                  for name, scale, unit, description in PARAM_CHANNELS]
    return ObservationLayout(chans)

"""The observation layout: the channels of an observation by name, with their scales and units.

An observation of the lander environments is a float32 vector; each channel is a physical
quantity divided by a fixed scale, so that every value stays within generous bounds (a value
beyond them saturates, as a sensor at the end of its range does). :class:`ObservationLayout`
names the channels in their order, and turns an observation into physical quantities
(:meth:`~ObservationLayout.decode`) and back (:meth:`~ObservationLayout.encode`), so that
controllers, figures and tests read ``decode(obs)["velocity_m_s"]`` instead of a column number.

This module is the single definition of the lander's channels: the scales below are the ones
the compiled step (``_step``) divides by, the channel order is the one it writes (a test checks
the two against each other), and :func:`lander_observation_layout` builds the layout of an
environment configuration (the damping channel's scale is that configuration's ``c_max``; the
privileged channels follow with ``observe_params=True``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "ACCEL_SCALE_M_S2",
    "HEIGHT_SCALE_M",
    "N_BASE_OBS",
    "N_PARAM_OBS",
    "OBS_BOUND",
    "PARAM_CHANNELS",
    "RATE_SCALE_RAD_S",
    "TIME_SCALE_S",
    "VELOCITY_SCALE_M_S",
    "Channel",
    "ObservationLayout",
    "lander_observation_layout",
]

#: Bound of the continuous observation components; values beyond it saturate (a sensor's range).
OBS_BOUND = 10.0
#: Scales of the lander's sensor channels (observation = value / scale).
HEIGHT_SCALE_M = 0.25
VELOCITY_SCALE_M_S = 5.0
ACCEL_SCALE_M_S2 = 100.0
RATE_SCALE_RAD_S = 50.0
TIME_SCALE_S = 1.0

#: The privileged channels (``observe_params=True``): a LanderParams field (the channel's name)
#: and its scale. The compiled step copies them from the lander's row, which
#: ``EnvConfig`` fills from these.
PARAM_CHANNELS: tuple[tuple[str, float, str, str], ...] = (
    ("lander_mass_kg", 1.0, "kg", "chassis mass m (whole lander)"),
    ("gravity_m_s2", 9.81, "m/s^2", "gravity"),
    ("ground_stiffness_N_per_m", 4000.0, "N/m", "ground stiffness"),
    ("ground_friction", 1.0, "", "ground friction coefficient"),
    ("touchdown_speed_m_s", 5.0, "m/s", "touchdown speed"),
)


@dataclass(frozen=True)
class Channel:
    """One channel of an observation.

    Attributes:
        name: the decoded quantity's name, its unit in it (``"height_m"``).
        scale: the physical value of one observation unit (value = observation x scale).
        unit: the unit of the decoded value (``""`` for a flag or a ratio).
        low, high: the observation's bounds (normalised units).
        description: what the channel measures.
        sensor: a continuous sensor: a scalar ``sensor_noise`` adds noise to it.
    """

    name: str
    scale: float
    unit: str
    low: float
    high: float
    description: str
    sensor: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale > 0.0):
            raise ValueError(f"channel {self.name!r}: scale = {self.scale!r} must be positive")
        if not self.low <= self.high:
            raise ValueError(f"channel {self.name!r}: low = {self.low!r} exceeds high = "
                             f"{self.high!r}")


class ObservationLayout:
    """The channels of an observation, in order (see the module docstring).

    ``decode(obs)`` takes one observation ``(dim,)`` or a batch ``(..., dim)`` and returns the
    physical quantities by channel name, float64 arrays of shape ``obs.shape[:-1]``;
    ``encode(values)`` is its inverse (saturated at the bounds, float32, as the environment
    gives it).
    """

    def __init__(self, channels: Sequence[Channel]):
        chans = tuple(channels)
        if not chans:
            raise ValueError("an observation layout needs at least one channel")
        names = [c.name for c in chans]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"channel names must be unique; repeated: {', '.join(dup)}")
        self.channels: tuple[Channel, ...] = chans
        self._index = {c.name: k for k, c in enumerate(chans)}
        self._scales = np.array([c.scale for c in chans], dtype=np.float64)

    # ------------------------------------------------------------------ structure --
    @property
    def names(self) -> tuple[str, ...]:
        """The channel names, in order."""
        return tuple(c.name for c in self.channels)

    @property
    def dim(self) -> int:
        """The length of an observation."""
        return len(self.channels)

    @property
    def low(self) -> np.ndarray:
        """The lower bounds, float32 ``(dim,)``."""
        return np.array([c.low for c in self.channels], dtype=np.float32)

    @property
    def high(self) -> np.ndarray:
        """The upper bounds, float32 ``(dim,)``."""
        return np.array([c.high for c in self.channels], dtype=np.float32)

    @property
    def scales(self) -> np.ndarray:
        """The scales, float64 ``(dim,)`` (a copy)."""
        return self._scales.copy()

    def index(self, name: str) -> int:
        """The position of channel ``name``; ValueError lists the valid names."""
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(f"unknown observation channel {name!r}; valid: "
                             f"{', '.join(self.names)}") from None

    def channel(self, name: str) -> Channel:
        """The channel called ``name``."""
        return self.channels[self.index(name)]

    def __len__(self) -> int:
        return len(self.channels)

    def __iter__(self) -> Iterator[Channel]:
        return iter(self.channels)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ObservationLayout) and other.channels == self.channels

    def __hash__(self) -> int:
        return hash(self.channels)

    def __repr__(self) -> str:
        return f"ObservationLayout({', '.join(self.names)})"

    # ---------------------------------------------------------- decode and encode --
    def decode(self, obs: ArrayLike) -> dict[str, np.ndarray]:
        """Physical quantities by channel name from one observation or a batch."""
        o = np.asarray(obs, dtype=np.float64)
        if o.ndim == 0 or o.shape[-1] != self.dim:
            raise ValueError(f"obs must have shape (..., {self.dim}); got {np.shape(obs)}")
        return {c.name: o[..., k] * c.scale for k, c in enumerate(self.channels)}

    def encode(self, values: Mapping[str, ArrayLike]) -> np.ndarray:
        """The observation(s) of physical quantities ``values`` (every channel by name; arrays
        broadcast together), divided by the scales and saturated at the bounds, as float32."""
        missing = [n for n in self.names if n not in values]
        unknown = [n for n in values if n not in self._index]
        if missing or unknown:
            raise ValueError(
                "values must name every channel exactly"
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + (f"; unknown: {', '.join(unknown)}" if unknown else ""))
        cols = np.broadcast_arrays(*(np.asarray(values[n], dtype=np.float64)
                                     for n in self.names))
        out = np.stack(cols, axis=-1) / self._scales
        return np.clip(out, self.low, self.high).astype(np.float32)


def _base_channels(c_max: float) -> tuple[Channel, ...]:
    b = OBS_BOUND
    return (
        Channel("height_m", HEIGHT_SCALE_M, "m", -b, b,
                "hinge (chassis) height above the ground", sensor=True),
        Channel("velocity_m_s", VELOCITY_SCALE_M_S, "m/s", -b, b,
                "vertical velocity of the chassis (up > 0)", sensor=True),
        Channel("specific_force_m_s2", ACCEL_SCALE_M_S2, "m/s^2", -b, b,
                "payload accelerometer: y'' + g (up > 0), mean over the last step", sensor=True),
        Channel("deflection_fraction", 1.0, "", -b, b,
                "leg deflection from its touchdown angle, in full stroke angles "
                "(LanderParams.stroke_angle_rad)", sensor=True),
        Channel("deflection_rate_rad_s", RATE_SCALE_RAD_S, "rad/s", -b, b,
                "leg deflection rate", sensor=True),
        Channel("foot_contact", 1.0, "", 0.0, 1.0, "the foot presses the ground (0 or 1)"),
        Channel("ratchet_engaged", 1.0, "", 0.0, 1.0,
                "the ratchet was engaged during the last step (0 or 1)"),
        Channel("damping_command_Nms_per_rad", c_max, "N m s/rad", 0.0, b,
                "commanded hinge damping in force (the passive damping not included)"),
        Channel("time_s", TIME_SCALE_S, "s", 0.0, b, "time since touchdown"),
    )


#: Channels of the lander's base observation (what a real lander measures).
N_BASE_OBS = len(_base_channels(1.0))
#: Privileged channels appended with ``observe_params=True``.
N_PARAM_OBS = len(PARAM_CHANNELS)


def lander_observation_layout(c_max: float, observe_params: bool = False) -> ObservationLayout:
    """The layout of ``vrd_gym/VRDLander-v0``'s observation: the nine sensor channels (the
    damping channel scaled by ``c_max`` [N m s/rad]) and, with ``observe_params``, the five
    privileged parameters (:data:`PARAM_CHANNELS`)."""
    chans = list(_base_channels(float(c_max)))
    if observe_params:
        chans += [Channel(name, scale, unit, 0.0, OBS_BOUND, description + " (privileged)")
                  for name, scale, unit, description in PARAM_CHANNELS]
    return ObservationLayout(chans)

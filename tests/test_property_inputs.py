"""Property: over the parameter and environment-argument space, every draw is either refused
with a ValueError naming a field or argument, or finishes a landing with finite metrics (the
info's documented ``inf`` aside) and an energy balance within ``ENERGY_TOLERANCE``.

A draw takes every numeric ``LanderParams`` field and environment argument at its default or
from a band around it (log-uniform over a factor of 4 each way, uniform within its range where
that is narrower), and at most one field and one argument from the bad values a user types
(negative, zero, NaN, infinities, 1e308, None, bools, strings, lists, complex); then one seeded
episode of random actions runs in ``VRDLanderEnv`` and one passive drop in ``simulate_drop``.
The default tier runs 120 derandomised draws (deadline off: a draw is at most two short
landings; a few seconds), the ``slow`` variant a thousand random ones.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import fields
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from vrd_gym.envs import VRDLanderEnv
from vrd_gym.envs._config import _ARGUMENT_NAMES, NEVER
from vrd_gym.params import OPTIONAL_FIELDS, SPRING_MODELS, LanderParams
from vrd_gym.simulation import ENERGY_TOLERANCE, EnergyBalanceWarning, simulate_drop

_DEFAULTS = LanderParams()
_NUMERIC = [f.name for f in fields(LanderParams) if f.name not in ("spring_model", "damped")]
#: Fields whose valid range is bounded (drawn uniformly inside it, not in a band).
_BOUNDED = {"leg_mass_position": (0.05, 1.0), "end_angle_deg": (-35.0, -10.0),
            "u_deg": (-8.0, 8.0), "ground_friction": (0.0, 1.0), "stroke_m": (0.05, 0.15)}
#: Fields left at their defaults unless drawn bad (their model defaults depend on the model).
_MODEL_FIELDS = {"spring_preload_Nm", "spring_rate_Nm_per_rad", "touchdown_velocity_m_s",
                 "leg_inertia_kgm2"}
_BAD = [-1.0, 0.0, -0.0, math.nan, math.inf, -math.inf, 1e308, None, True, "1.0", [1.0]]
#: The metrics the info may leave undefined (inf), with the flag that says so.
_SENTINEL = {"inversion_time", "deceleration_time", "bottom_out_time", "theoretical_best",
             "eta_E_eff", "eps_peak_vs_theoretical", "eps_eta_vs_theoretical"}
#: DropMetrics' undefined values (NaN) for library users.
_NAN_OK = _SENTINEL | {"peak_over_best"}


def _band(name: str) -> st.SearchStrategy[float]:
    if name in _BOUNDED:
        lo, hi = _BOUNDED[name]
        return st.floats(lo, hi)
    x = getattr(_DEFAULTS, name)
    if not x:  # a zero default (the friction): its own small band
        return st.floats(0.0, 1.0)
    return st.floats(math.log(x / 4.0), math.log(x * 4.0)).map(math.exp)


_ENV = {
    "c_max": st.floats(0.05, 1.0),
    "w_peak": st.floats(0.0, 5.0),
    "w_rebound": st.floats(0.0, 5.0),
    "w_bottom": st.floats(0.0, 5.0),
    "w_crash": st.floats(0.0, 20.0),
    "sensor_noise": st.floats(0.0, 0.2),
    "settle_clearance": st.floats(0.0, 0.05),
    "settle_energy_fraction": st.floats(0.0, 0.1),
    "settle_time": st.floats(0.0, 0.2),
    "sim_dt": st.sampled_from([2.5e-5, 5e-5]),
}
_ENV_BAD = [-1.0, math.nan, math.inf, 1e308, None, True, "abc", [1.0, 2.0], 1j]


def _is_bad_param(name: str, value: Any) -> bool:
    """``value`` is not a valid ``name`` of LanderParams on its own (its range, its type)."""
    if value is None:
        return name not in OPTIONAL_FIELDS
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return True
    return not (math.isfinite(value) and LanderParams._RANGES[name].contains(float(value)))


_DRAW = st.fixed_dictionaries({
    # every field: its default, or a value of its band (the model-dependent ones: default)
    "params": st.fixed_dictionaries({
        name: st.just(getattr(_DEFAULTS, name)) if name in _MODEL_FIELDS
        else st.one_of(st.just(getattr(_DEFAULTS, name)), _band(name)) for name in _NUMERIC}),
    "spring": st.sampled_from(SPRING_MODELS),
    "damped": st.booleans(),
    # at most one bad value a user might type, in a field ...
    "bad_param": st.one_of(st.none(), st.none(),
                           st.tuples(st.sampled_from(_NUMERIC), st.sampled_from(_BAD))),
    # ... and environment arguments from their bands, at most one of them bad
    "env": st.fixed_dictionaries({name: st.one_of(st.none(), strategy)
                                  for name, strategy in _ENV.items()}),
    "bad_env": st.one_of(st.none(), st.none(),
                         st.tuples(st.sampled_from(sorted(_ENV)), st.sampled_from(_ENV_BAD))),
    "seed": st.integers(0, 2**16),
})


def _names_one(exc: ValueError, names: set[str]) -> bool:
    return any(n in str(exc) for n in names)


def _check_draw(draw: dict[str, Any]) -> str:
    """Refused naming a field, or a finite landing within the energy tolerance; returns which."""
    values = dict(draw["params"])
    values["spring_model"] = draw["spring"]
    values["damped"] = draw["damped"]
    if draw["spring"] == "vrd":  # its torque is the drum's: these two are not its fields
        values["spring_preload_Nm"] = values["spring_rate_Nm_per_rad"] = None
    bad_params: set[str] = set()
    if draw["bad_param"] is not None:
        name, value = draw["bad_param"]
        values[name] = value
        if _is_bad_param(name, value):
            bad_params = {name}
    env_args = {k: v for k, v in draw["env"].items() if v is not None}
    bad_env: set[str] = set()
    if draw["bad_env"] is not None:
        name, value = draw["bad_env"]
        env_args[name] = value
        bad_env = {name}
    every_name = set(_NUMERIC) | {"spring_model", "damped"} | set(_ARGUMENT_NAMES)
    try:
        p = LanderParams(**values)
    except ValueError as exc:
        assert _names_one(exc, bad_params or every_name), (exc, bad_params)
        return "refused"
    assert not bad_params, f"accepted bad values of {bad_params}: {values}"
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnergyBalanceWarning)  # beyond the tolerance: a failure
        try:
            env = VRDLanderEnv(params=p, **env_args)
        except ValueError as exc:
            # a bad argument, or a parameter the environment cannot take (the drop, the drum, the
            # step on this lander)
            assert _names_one(exc, bad_env | set(_NUMERIC) if bad_env else every_name), \
                (exc, bad_env)
            return "refused"
        assert not bad_env, f"accepted bad arguments {bad_env}: {env_args}"
        rng = np.random.default_rng(draw["seed"])
        env.reset(seed=draw["seed"])
        total = 0.0
        while True:
            _, r, term, trunc, info = env.step(rng.uniform(-1.0, 1.0, 2).astype(np.float32))
            assert math.isfinite(r)
            total += r
            if term or trunc:
                break
        for key, value in info.items():
            assert not (isinstance(value, float) and math.isnan(value)), key
            if isinstance(value, float) and math.isinf(value):
                assert key in _SENTINEL and value == NEVER, (key, value)
        assert total == pytest.approx(info["episode_return"], rel=1e-9, abs=1e-9)
        assert info["energy_balance_error"] <= ENERGY_TOLERANCE * info["energy_initial"]
        m = simulate_drop(p, sim_dt=env.config.sim_dt, duration_s=0.5, record_every=None).metrics
        for key, value in m.to_dict().items():
            if isinstance(value, float) and key not in _NAN_OK:
                assert math.isfinite(value), (key, value)
        assert m.energy_balance_error <= ENERGY_TOLERANCE * m.energy_initial
    return "landed"


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(_DRAW)
def test_every_draw_is_refused_naming_a_field_or_lands_finite_and_balanced(draw):
    event(_check_draw(draw))


@pytest.mark.slow
@settings(max_examples=1000, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(_DRAW)
def test_every_draw_is_refused_or_lands_many(draw):
    event(_check_draw(draw))

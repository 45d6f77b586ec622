"""The actuators as they are: the damper's first-order lag and the ratchet pawl's delay, in the
planar environment (on by default) and the first environment (off by default, its numbers
unchanged)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vrd_gym.envs import EnvConfig, VRDLanderEnv
from vrd_gym.envs.planar import PlanarEnvConfig, VRDPlanarLanderEnv
from vrd_gym.simulation import LanderBatch


def _planar_step_response(tau, steps=40, **kwargs):
    env = VRDPlanarLanderEnv(sensor_noise=0.0, damper_time_constant=tau, **kwargs)
    obs, _ = env.reset(seed=0)
    layout = env.observation_layout
    seen = []
    for _ in range(steps):  # full damping on leg 1 from the first step, legs 2-3 open
        obs, *_ = env.step(np.array([1.0, -1.0, -1.0, -1.0], np.float32))
        d = layout.decode(obs)
        seen.append((d["leg1_damping_Nms_per_rad"], d["legs23_damping_Nms_per_rad"]))
    return env, np.array(seen)


@pytest.mark.parametrize("tau", [0.01, 0.004])
def test_planar_damping_step_response_is_the_exponential(tau):
    env, seen = _planar_step_response(tau)
    cfg = env.config
    dt, c_max = cfg.ctrl_dt, cfg.c_max
    k = np.arange(seen.shape[0])
    # the mean over step k of c_max (1 - exp(-t / tau)), t from k dt to (k + 1) dt
    mean = c_max * (1.0 - tau / dt * (np.exp(-k * dt / tau) - np.exp(-(k + 1) * dt / tau)))
    np.testing.assert_allclose(seen[:, 0], mean, rtol=1e-6, atol=1e-7)  # (float32 obs)
    assert np.all(seen[:, 1] == 0.0)
    # the time constant: 63 % of the step after tau
    at_tau = int(round(tau / dt))
    end = c_max * (1 - math.exp(-at_tau * dt / tau))
    assert seen[at_tau - 1, 0] < end < seen[at_tau, 0]


def test_planar_without_lag_acts_at_once():
    _, seen = _planar_step_response(0.0, steps=3)
    np.testing.assert_allclose(seen[:, 0], PlanarEnvConfig().c_max, rtol=1e-6)


@pytest.mark.parametrize("delay, steps", [(0.005, 5), (0.0025, 3), (0.0, 0)])
def test_planar_ratchet_engages_after_its_delay(delay, steps):
    env = VRDPlanarLanderEnv(sensor_noise=0.0, ratchet_delay=delay)
    obs, _ = env.reset(seed=0)
    layout = env.observation_layout
    engaged = []
    for k in range(12):
        cmd = 1.0 if k < 9 else -1.0  # commanded for 9 steps, then released
        obs, *_ = env.step(np.array([-1.0, cmd, -1.0, -1.0], np.float32))
        d = layout.decode(obs)
        engaged.append((d["leg1_ratchet"], d["legs23_ratchet"]))
    engaged = np.array(engaged)
    expected = [1.0 if steps <= k < 9 else 0.0 for k in range(12)]
    np.testing.assert_array_equal(engaged[:, 0], expected)
    assert np.all(engaged[:, 1] == 0.0)


def test_first_env_lag_off_by_default_and_on_when_asked():
    assert EnvConfig().damper_time_constant == 0.0 and EnvConfig().ratchet_delay == 0.0
    env = VRDLanderEnv(damper_time_constant=0.01, ratchet_delay=0.003)
    obs, _ = env.reset(seed=0)
    seen = []
    for _ in range(6):
        obs, *_ = env.step(np.array([1.0, 1.0], np.float32))
        d = env.observation_layout.decode(obs)
        seen.append((d["damping_command_Nms_per_rad"], d["ratchet_engaged"]))
    seen = np.array(seen)
    k = np.arange(6)
    tau, dt, c_max = 0.01, 1e-3, env.config.c_max
    mean = c_max * (1.0 - tau / dt * (np.exp(-k * dt / tau) - np.exp(-(k + 1) * dt / tau)))
    np.testing.assert_allclose(seen[:, 0], mean, rtol=1e-6)
    np.testing.assert_array_equal(seen[:, 1], [0, 0, 0, 1, 1, 1])


@pytest.mark.parametrize("action", [(-1.0, -1.0), (0.3, 1.0), (1.0, -1.0)])
def test_first_env_unchanged_with_the_option_off(action):
    """With the actuators ideal (the default), a constant action gives, step after step, the
    simulation layer's own landing under that damping and ratchet, to the bit."""
    env = VRDLanderEnv()
    env.reset(seed=0)
    cfg = env.config
    p = env.unwrapped.params
    a0 = float(np.float32(action[0]))  # (the action as the env gets it)
    c = cfg.c_min + 0.5 * (a0 + 1.0) * (cfg.c_max - cfg.c_min)
    batch = LanderBatch([p], cfg.sim_dt)
    damping = np.array([p.effective_hinge_damping + c])
    ratchet = np.array([action[1] > 0.0])
    for _ in range(400):
        _, _, term, trunc, _ = env.step(np.array(action, np.float32))
        batch.step(damping, ratchet, cfg.n_substeps)
        np.testing.assert_array_equal(env.state, batch.state[0])
        if term or trunc:
            break


def test_bad_actuator_arguments():
    for cls in (EnvConfig, PlanarEnvConfig):
        for name, value in (("damper_time_constant", -0.1), ("ratchet_delay", 5.0),
                            ("damper_time_constant", float("nan"))):
            with pytest.raises(ValueError, match=name) as exc:
                cls(**{name: value})
            assert "\n" not in str(exc.value)

"""The envs layer's public seams: the observation layout, the EnvConfig object, and the vector
environment's disabled autoreset, per-sub-environment parameters and physical quantities."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vrd_gym  # noqa: F401 - registers the environment
from vrd_gym import LanderParams
from vrd_gym.envs import (
    Channel,
    EnvConfig,
    ObservationLayout,
    VRDLanderEnv,
    VRDLanderVectorEnv,
    lander_observation_layout,
)


# ------------------------------------------------------------------ the layout --
def test_the_layout_names_the_documented_channels_in_order():
    base = lander_observation_layout(c_max=0.2)
    assert base.names == ("height_m", "velocity_m_s", "specific_force_m_s2",
                          "deflection_fraction", "deflection_rate_rad_s", "foot_contact",
                          "ratchet_engaged", "damping_command_Nms_per_rad", "time_s")
    # the scales of the environment's Observation Space table
    np.testing.assert_array_equal(base.scales, [0.25, 5.0, 100.0, 1.0, 50.0, 1.0, 1.0, 0.2, 1.0])
    full = lander_observation_layout(c_max=0.5, observe_params=True)
    assert full.dim == 14 and full.names[9:] == (
        "lander_mass_kg", "gravity_m_s2", "ground_stiffness_N_per_m", "ground_friction",
        "touchdown_speed_m_s")
    assert full.channel("damping_command_Nms_per_rad").scale == 0.5
    env = VRDLanderEnv(observe_params=True, c_max=0.5)
    assert env.observation_layout == full
    np.testing.assert_array_equal(env.observation_space.low, full.low)
    np.testing.assert_array_equal(env.observation_space.high, full.high)


def test_decode_and_encode_are_inverse_and_saturate_like_the_sensors():
    layout = lander_observation_layout(c_max=0.2)
    obs = np.random.default_rng(0).uniform(-2, 2, (5, 9)).astype(np.float32)
    obs[:, 5:7] = np.abs(obs[:, 5:7]) > 1  # the flags
    obs[:, 7:] = np.abs(obs[:, 7:])
    values = layout.decode(obs)
    assert values["velocity_m_s"].shape == (5,) and values["velocity_m_s"].dtype == np.float64
    np.testing.assert_array_equal(values["velocity_m_s"], obs[:, 1].astype(np.float64) * 5.0)
    np.testing.assert_array_equal(layout.encode(values), obs)
    one = layout.decode(obs[0])
    assert one["time_s"].shape == () and float(one["time_s"]) == pytest.approx(obs[0, 8])
    # a value beyond a sensor's range saturates at the bound, as the environment's does
    values["height_m"] = np.full(5, 100.0)  # 400 units of 0.25 m
    assert np.all(layout.encode(values)[:, 0] == 10.0)


def test_bad_layout_use_names_what_is_wrong():
    layout = lander_observation_layout(c_max=0.2)
    with pytest.raises(ValueError, match="unknown observation channel 'speed'.*velocity_m_s"):
        layout.index("speed")
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 9\)"):
        layout.decode(np.zeros(14))
    with pytest.raises(ValueError, match="missing: .*time_s"):
        layout.encode({"height_m": 0.1})
    with pytest.raises(ValueError, match="repeated: a"):
        ObservationLayout([Channel("a", 1.0, "", 0, 1, ""), Channel("a", 1.0, "", 0, 1, "")])
    with pytest.raises(ValueError, match="scale"):
        Channel("a", 0.0, "", 0, 1, "")


def test_the_observation_is_the_layout_encoding_of_the_physical_state():
    """The compiled step writes each channel where the layout says, with its scale: the
    observation equals the encoding of the quantities computed from the state."""
    envs = VRDLanderVectorEnv(4, domain="table5", observe_params=True,
                              autoreset_mode=AutoresetMode.DISABLED)
    layout = envs.observation_layout
    obs, _ = envs.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(60):
        obs, *_ = envs.step(rng.uniform(-1, 1, (4, 2)))
    q = envs.quantities()
    params = envs.params
    g = np.array([p.gravity_m_s2 for p in params])
    s = np.array([p.leg_length_m for p in params])
    foot = q["y"] + s * np.sin(q["theta"])
    values = {
        "height_m": q["y"], "velocity_m_s": q["vy"], "specific_force_m_s2": q["acc"] + g,
        "deflection_fraction": q["phi"] / np.array([p.stroke_angle_rad for p in params]),
        "deflection_rate_rad_s": envs.state[:, 3], "foot_contact": (foot < 0.0).astype(float),
        "ratchet_engaged": q["ratchet"],
        "damping_command_Nms_per_rad": q["damping"] - np.array(
            [p.effective_hinge_damping for p in params]),
        "time_s": q["t"],
        **{name: np.array([getattr(p, name) for p in params]) for name in layout.names[9:]},
    }
    np.testing.assert_allclose(obs, layout.encode(values), rtol=2e-6, atol=2e-6)
    assert q["t"][0] == pytest.approx(0.06)


# ------------------------------------------------------------------ EnvConfig --
def test_the_config_object_or_the_keywords_give_the_same_environment():
    cfg = EnvConfig(domain="table5", w_crash=5.0, max_episode_steps=300)
    assert cfg.kwargs == {"domain": "table5", "w_crash": 5.0, "max_episode_steps": 300}
    assert repr(cfg) == "EnvConfig(domain='table5', w_crash=5.0, max_episode_steps=300)"
    assert EnvConfig(**cfg.kwargs).kwargs == cfg.kwargs
    a = VRDLanderVectorEnv(3, config=cfg)
    b = VRDLanderVectorEnv(3, **cfg.kwargs)
    assert a.config is cfg and a.max_episode_steps == 300
    np.testing.assert_array_equal(a.reset(seed=2)[0], b.reset(seed=2)[0])
    single = VRDLanderEnv(config=cfg)
    np.testing.assert_array_equal(single.reset(seed=2)[0], a.reset(seed=2)[0][0])
    linear = cfg.replace(spring="linear")
    assert linear.kwargs["spring"] == "linear" and "spring" not in cfg.kwargs
    assert cfg.time_limit_s == pytest.approx(0.3)
    assert math.isinf(cfg.replace(max_episode_steps=None).time_limit_s)


def test_config_and_keywords_are_exclusive_and_names_are_checked():
    cfg = EnvConfig(domain="table5")
    with pytest.raises(ValueError, match="not both.*c_max=0.5"):
        VRDLanderEnv(config=cfg, c_max=0.5)
    with pytest.raises(ValueError, match="not both.*max_episode_steps=10"):
        VRDLanderVectorEnv(2, config=cfg, max_episode_steps=10)
    with pytest.raises(ValueError, match="config must be an EnvConfig"):
        VRDLanderEnv(config={"domain": "table5"})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown environment argument.*'c_maxx'"):
        cfg.replace(c_maxx=0.5)
    with pytest.raises(ValueError, match="c_max"):
        cfg.replace(c_max=-1.0)


@pytest.mark.optional
def test_make_vec_env_takes_the_config():
    pytest.importorskip("stable_baselines3")
    from vrd_gym.sb3 import make_vec_env  # noqa: PLC0415 - needs the optional dependency

    venv = make_vec_env(2, seed=0, config=EnvConfig(observe_params=True))
    assert venv.reset().shape == (2, 14)
    with pytest.raises(ValueError, match="not both"):
        make_vec_env(2, config=EnvConfig(), observe_params=True)


# ----------------------------------------------- the vector env's new options --
def test_disabled_autoreset_runs_each_episode_to_its_end_and_no_further():
    envs = VRDLanderVectorEnv(3, max_episode_steps=30, autoreset_mode=AutoresetMode.DISABLED)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.DISABLED
    envs.reset(seed=0)
    ended_at: dict[int, int] = {}
    last: dict[int, np.ndarray] = {}
    for k in range(1, 51):
        if k == 11:  # lander 2 starts again: its episode ends 10 steps after the others'
            envs.reset(options={"reset_mask": np.array([False, False, True])})
        before = envs.quantities()["t"].copy()
        obs, rew, term, trunc, _ = envs.step(np.zeros((3, 2)))
        for i in ended_at:  # sitting out: nothing moves, nothing is earned
            np.testing.assert_array_equal(obs[i], last[i])
            assert rew[i] == 0.0 and not term[i] and not trunc[i]
            assert envs.quantities()["t"][i] == before[i]
        for i in np.flatnonzero(term | trunc):
            ended_at[int(i)] = k
            last[int(i)] = obs[i].copy()
    assert ended_at == {0: 30, 1: 30, 2: 40}
    obs, _ = envs.reset(options={"reset_mask": np.array([True, False, False])})
    assert obs[0, 8] == 0.0 and obs[1, 8] > 0.0
    obs, rew, *_ = envs.step(np.zeros((3, 2)))
    assert envs.quantities()["t"][0] == pytest.approx(1e-3) and rew[1] == 0.0


def test_disabled_autoreset_episodes_equal_the_single_environment():
    envs = VRDLanderVectorEnv(3, domain="table5", autoreset_mode=AutoresetMode.DISABLED,
                              max_episode_steps=400)
    obs, _ = envs.reset(seed=11)
    done = np.zeros(3, bool)
    returns = np.zeros(3)
    infos = [None] * 3
    while not done.all():
        obs, rew, term, trunc, info = envs.step(np.tile([0.2, 1.0], (3, 1)))
        returns += rew
        for i in np.flatnonzero(term | trunc):
            infos[i] = {k: v[i] for k, v in info.items() if not k.startswith("_")}
        done |= term | trunc
    for i in range(3):
        env = VRDLanderEnv(domain="table5", max_episode_steps=400)
        env.reset(seed=11 + i)
        total = 0.0
        while True:
            _, r, term, trunc, info = env.step(np.array([0.2, 1.0]))
            total += r
            if term or trunc:
                break
        assert returns[i] == total and infos[i]["episode_return"] == info["episode_return"]


def test_reset_takes_one_parameter_set_per_sub_environment():
    ps = [LanderParams(lander_mass_kg=m) for m in (0.5, 1.0, 1.5)]
    envs = VRDLanderVectorEnv(3)
    envs.reset(seed=0, options={"params": ps})
    assert envs.params == ps
    envs.reset(seed=0, options={"params": ps[1]})
    assert envs.params == [ps[1]] * 3
    with pytest.raises(ValueError, match="must hold 3 LanderParams"):
        envs.reset(options={"params": ps[:2]})
    with pytest.raises(ValueError, match="options\\['params'\\]"):
        envs.reset(options={"params": 1.0})

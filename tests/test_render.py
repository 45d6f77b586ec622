"""Rendering: rgb_array frames without a display, human mode, RecordVideo."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import vrd_gym  # noqa: F401 - registers the environment
from vrd_gym import ENV_ID
from vrd_gym.envs import VRDLanderEnv, VRDLanderVectorEnv
from vrd_gym.envs.render import LanderRenderer, display_available


def test_rgb_array_frames_are_uint8_and_change_with_the_state():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.dtype == np.uint8
    assert first.ndim == 3 and first.shape[2] == 3
    for _ in range(40):
        env.step(np.array([0.0, 1.0], np.float32))
    later = env.render()
    assert later.shape == first.shape and not np.array_equal(first, later)
    assert env.render() is not later  # a new array every call
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env_render_passive_checker(env.unwrapped)


def test_render_without_a_mode_warns_and_returns_none():
    env = VRDLanderEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_human_mode():
    env = VRDLanderEnv(render_mode="human")
    if display_available():  # pragma: no cover - needs a display
        env.reset(seed=0)
        assert env.step(np.zeros(2, np.float32))[0].shape == (9,)
        assert env.render() is None
    else:
        with pytest.warns(UserWarning, match="display"):
            env.reset(seed=0)
        assert env.render() is None  # warned once, then silent
    env.close()


def test_vector_env_renders_every_lander():
    envs = VRDLanderVectorEnv(3, render_mode="rgb_array", domain="bodies")
    envs.reset(seed=0)
    frames = envs.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    assert all(f.dtype == np.uint8 and f.shape == frames[0].shape for f in frames)


def test_renderer_rejects_tiny_frames():
    with pytest.raises(ValueError, match="64"):
        LanderRenderer(32, 32)


@pytest.mark.optional
def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make(ENV_ID, render_mode="rgb_array", max_episode_steps=40)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True,
                                   disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 0

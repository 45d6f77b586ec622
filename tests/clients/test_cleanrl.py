"""CleanRL's continuous PPO loop on the lander, on SyncVectorEnv and on the native vector env.

CleanRL is a collection of single-file scripts, not a library: the loop below is adapted,
trimmed, from the loop of its ``ppo_continuous_action.py`` (MIT licence, Copyright (c) 2019
CleanRL developers, https://github.com/vwxyzjn/cleanrl), with its agent, its wrappers and its
defaults, without the command line, the logging and the saving. Written for Gymnasium 0.29, it
needs three changes on Gymnasium 1.x, marked ``# Gymnasium 1.x`` below:

1. ``TransformObservation`` takes the observation space of its result (a third argument);
2. the statistics of the finished episodes are the dict form of the final info
   (``infos["final_info"]["episode"]["r"][mask]``, no longer a list of per-env dicts), and,
   with the vector wrappers, ``infos["episode"]``;
3. the loop assumes that an ended sub-environment is reset in the same step (its
   ``next_done`` marks the first observation of the next episode): ``SAME_STEP`` autoreset.

On the native vector env the same wrappers are those of ``gymnasium.wrappers.vector``, whose
``NormalizeObservation`` takes only ``NEXT_STEP`` autoreset (Gymnasium 1.4): there the step
after an episode's end is the reset, its action ignored and its reward 0, and the loop leaves
those steps out of the update (a fourth change, marked ``# NEXT_STEP``).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import vrd_gym
from vrd_gym.envs import EnvConfig, VRDLanderVectorEnv

torch = pytest.importorskip("torch")
pytestmark = [pytest.mark.optional, pytest.mark.training]

from torch import nn  # noqa: E402
from torch.distributions.normal import Normal  # noqa: E402

#: Episodes of at most 200 control steps (4 s), so that a short run sees a dozen of them.
CONFIG = EnvConfig(max_episode_steps=200)


@dataclass
class Args:
    """CleanRL's defaults, but the length of the run and the size of its batches."""

    seed: int = 1
    total_timesteps: int = 3072
    learning_rate: float = 3e-4
    num_envs: int = 4
    num_steps: int = 256
    anneal_lr: bool = True
    gamma: float = 0.99
    gae_lambda: float = 0.95
    num_minibatches: int = 4
    update_epochs: int = 2
    norm_adv: bool = True
    clip_coef: float = 0.2
    clip_vloss: bool = True
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5


def make_env(gamma: float):
    """CleanRL's ``make_env``: the lander with CleanRL's wrappers, in its order."""

    def thunk() -> gym.Env:
        env = gym.make(vrd_gym.ENV_ID, config=CONFIG, max_episode_steps=CONFIG.max_episode_steps)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        env = gym.wrappers.NormalizeObservation(env)
        # Gymnasium 1.x: the observation space of the result
        env = gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10),
                                                env.observation_space)
        env = gym.wrappers.NormalizeReward(env, gamma=gamma)
        env = gym.wrappers.TransformReward(env, lambda reward: np.clip(reward, -10, 10))
        return env

    return thunk


def make_native(args: Args) -> gym.vector.VectorEnv:
    """The same wrappers on the native vector env: their ``gymnasium.wrappers.vector`` forms."""
    from gymnasium.wrappers import vector as vw  # noqa: PLC0415

    envs = VRDLanderVectorEnv(args.num_envs, config=CONFIG,
                              autoreset_mode=AutoresetMode.NEXT_STEP)  # NEXT_STEP
    envs = vw.RecordEpisodeStatistics(envs)
    envs = vw.ClipAction(envs)
    envs = vw.NormalizeObservation(envs)
    envs = vw.TransformObservation(envs, lambda obs: np.clip(obs, -10, 10),
                                   envs.observation_space)
    envs = vw.NormalizeReward(envs, gamma=args.gamma)
    return vw.TransformReward(envs, lambda reward: np.clip(reward, -10, 10))


def layer_init(layer: nn.Linear, std: float = np.sqrt(2), bias_const: float = 0.0) -> nn.Linear:
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    def __init__(self, envs: gym.vector.VectorEnv):
        super().__init__()
        n_obs = int(np.prod(envs.single_observation_space.shape))
        n_act = int(np.prod(envs.single_action_space.shape))
        self.critic = nn.Sequential(
            layer_init(nn.Linear(n_obs, 64)), nn.Tanh(),
            layer_init(nn.Linear(64, 64)), nn.Tanh(),
            layer_init(nn.Linear(64, 1), std=1.0),
        )
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(n_obs, 64)), nn.Tanh(),
            layer_init(nn.Linear(64, 64)), nn.Tanh(),
            layer_init(nn.Linear(64, n_act), std=0.01),
        )
        self.actor_logstd = nn.Parameter(torch.zeros(1, n_act))

    def get_value(self, x):
        return self.critic(x)

    def get_action_and_value(self, x, action=None):
        action_mean = self.actor_mean(x)
        action_std = torch.exp(self.actor_logstd.expand_as(action_mean))
        probs = Normal(action_mean, action_std)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


def finished_episodes(infos: dict) -> list[tuple[float, float]]:
    """(return recorded by RecordEpisodeStatistics, the env's own ``episode_return``) of the
    episodes that ended this step. Gymnasium 1.x: the dict form of the final info."""
    final = infos.get("final_info", infos)  # NEXT_STEP: the metrics at the top
    stats, mask = ((infos["episode"], infos["_episode"]) if "episode" in infos  # vector wrapper
                   else (final.get("episode"), final.get("_episode")))
    if stats is None:
        return []
    ended = np.flatnonzero(mask)
    return [(float(stats["r"][i]), float(final["episode_return"][i])) for i in ended]


def train(envs: gym.vector.VectorEnv, args: Args) -> dict:
    """CleanRL's loop (collection, GAE, clipped PPO update); returns what the test checks."""
    num_iterations = args.total_timesteps // (args.num_envs * args.num_steps)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    agent = Agent(envs)
    before = [p.detach().clone() for p in agent.parameters()]
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    shape = (args.num_steps, args.num_envs)
    obs = torch.zeros(shape + envs.single_observation_space.shape)
    actions = torch.zeros(shape + envs.single_action_space.shape)
    logprobs, rewards, dones, values = (torch.zeros(shape) for _ in range(4))

    next_step = envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    trained = torch.ones(shape, dtype=torch.bool)  # NEXT_STEP: False at the reset steps
    global_step = 0
    episodes: list[tuple[float, float]] = []
    losses: list[float] = []
    steps_trained = 0
    next_obs, _ = envs.reset(seed=args.seed)
    next_obs = torch.Tensor(next_obs)
    next_done = torch.zeros(args.num_envs)
    for iteration in range(1, num_iterations + 1):
        if args.anneal_lr:
            frac = 1.0 - (iteration - 1.0) / num_iterations
            optimizer.param_groups[0]["lr"] = frac * args.learning_rate
        for step in range(args.num_steps):
            global_step += args.num_envs
            obs[step] = next_obs
            dones[step] = next_done
            if next_step:  # NEXT_STEP: this step resets the sub-environments that ended
                trained[step] = next_done == 0
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
                values[step] = value.flatten()
            actions[step] = action
            logprobs[step] = logprob
            next_obs, reward, terminations, truncations, infos = envs.step(action.numpy())
            rewards[step] = torch.tensor(reward).view(-1)
            next_obs = torch.Tensor(next_obs)
            next_done = torch.Tensor(np.logical_or(terminations, truncations))
            episodes += finished_episodes(infos)

        with torch.no_grad():  # bootstrap value if not done
            next_value = agent.get_value(next_obs).reshape(1, -1)
            advantages = torch.zeros_like(rewards)
            lastgaelam = 0
            for t in reversed(range(args.num_steps)):
                if t == args.num_steps - 1:
                    nextnonterminal, nextvalues = 1.0 - next_done, next_value
                else:
                    nextnonterminal, nextvalues = 1.0 - dones[t + 1], values[t + 1]
                delta = rewards[t] + args.gamma * nextvalues * nextnonterminal - values[t]
                advantages[t] = lastgaelam = (
                    delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
                )
            returns = advantages + values

        b_obs = obs.reshape((-1,) + envs.single_observation_space.shape)
        b_logprobs = logprobs.reshape(-1)
        b_actions = actions.reshape((-1,) + envs.single_action_space.shape)
        b_advantages, b_returns, b_values = (x.reshape(-1) for x in (advantages, returns, values))
        b_inds = np.flatnonzero(trained.reshape(-1).numpy())  # NEXT_STEP: no reset step
        steps_trained += b_inds.size
        for _epoch in range(args.update_epochs):
            np.random.shuffle(b_inds)
            for mb in np.array_split(b_inds, args.num_minibatches):
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(b_obs[mb],
                                                                              b_actions[mb])
                ratio = (newlogprob - b_logprobs[mb]).exp()
                mb_adv = b_advantages[mb]
                if args.norm_adv:
                    mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(
                    -mb_adv * ratio,
                    -mb_adv * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef),
                ).mean()
                newvalue = newvalue.view(-1)
                if args.clip_vloss:
                    v_clipped = b_values[mb] + torch.clamp(newvalue - b_values[mb],
                                                           -args.clip_coef, args.clip_coef)
                    v_loss = 0.5 * torch.max((newvalue - b_returns[mb]) ** 2,
                                             (v_clipped - b_returns[mb]) ** 2).mean()
                else:
                    v_loss = 0.5 * ((newvalue - b_returns[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + v_loss * args.vf_coef
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
                losses.append(loss.item())
    changed = any(not torch.equal(a, b) for a, b in zip(before, agent.parameters(), strict=True))
    return {"global_step": global_step, "episodes": episodes, "losses": losses,
            "changed": changed, "steps_trained": steps_trained}


@pytest.mark.parametrize("vectorisation", ["SyncVectorEnv", "native"])
def test_cleanrl_ppo_continuous_action(vectorisation):
    """The run takes its steps, its losses stay finite, the networks move, and every
    finished episode's return as RecordEpisodeStatistics saw it (under the reward
    normalisation, which acts outside it) is the env's own ``episode_return``, a penalty."""
    args = Args()
    if vectorisation == "SyncVectorEnv":
        envs = SyncVectorEnv([make_env(args.gamma) for _ in range(args.num_envs)],
                             autoreset_mode=AutoresetMode.SAME_STEP)  # Gymnasium 1.x
    else:
        envs = make_native(args)
    assert isinstance(envs.single_action_space, gym.spaces.Box)
    out = train(envs, args)
    envs.close()
    assert out["global_step"] == args.total_timesteps
    # every step trained on, but NEXT_STEP's reset steps (one per finished episode at most)
    n_episodes = len(out["episodes"])
    assert args.total_timesteps - n_episodes <= out["steps_trained"] <= args.total_timesteps
    assert out["steps_trained"] < args.total_timesteps or vectorisation == "SyncVectorEnv"
    assert len(out["losses"]) == 3 * args.update_epochs * args.num_minibatches
    assert np.isfinite(out["losses"]).all() and out["changed"]
    episodes = np.array(out["episodes"])
    assert len(episodes) >= 2 * args.num_envs  # at most 200 steps each, 768 per sub-env
    recorded, own = episodes.T
    np.testing.assert_allclose(recorded, own, rtol=1e-6, atol=1e-9)
    assert np.isfinite(own).all() and (own < 0.0).all()

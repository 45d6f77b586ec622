"""One way to run episodes: :func:`rollout`, a policy or an action schedule on a batch of
landings, through the package's native vector environment.

Every episode loop of the package is this one: the benchmark's runner, the oracle (its
closed-loop bases and its candidate schedules), the figures and the tests. The episodes run side
by side on the vector environment in its disabled-autoreset mode (an episode that has ended sits
out the steps of the others, at no cost), in batches of ``batch_size``; episode ``i`` is seeded
``seed + i``, so the results do not depend on the batch size: episode ``i`` is the landing a
single environment reset with ``seed + i`` gives.

::

    from vrd_gym.envs import EnvConfig
    from vrd_gym.policies import make_policy, rollout

    run = rollout(make_policy("constant-force"), EnvConfig(domain="table5"), n_episodes=100,
                  seed=1000)
    run.returns.mean(), run.infos[0]["peak_over_best"]

The environment is any of the package's vector environments (``env``: the class or its
Gymnasium id; the lander's by default): one built as ``cls(n, config=..., autoreset_mode=
AutoresetMode.DISABLED, parallel=...)`` whose ``reset`` takes ``options={"params": ...}`` (one
parameter set or one per sub-environment), with a ``params`` list and a ``quantities()``
method (the physical quantities the histories record). Nothing here assumes the lander's
observation or action sizes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from gymnasium.envs.registration import load_env_creator
from gymnasium.envs.registration import spec as gym_spec
from gymnasium.vector import AutoresetMode
from numpy.typing import ArrayLike

from ..envs import AnyEnvConfig, EnvConfig, VRDLanderVectorEnv
from .base import Policy

__all__ = ["Rollout", "ScenarioLike", "join_rollouts", "rollout", "vector_env_class"]


class ScenarioLike(Protocol):
    """What :func:`rollout` takes as a scenario: a configuration and the first episode's seed
    (the benchmark's :class:`~vrd_gym.benchmark.Scenario` is one)."""

    @property
    def config(self) -> AnyEnvConfig: ...

    @property
    def seed(self) -> int: ...


@dataclass
class Rollout:
    """The outcome of a batch of episodes.

    Attributes:
        infos: the last step's info of each episode (the environment's metrics).
        params: each episode's parameters (``LanderParams`` for the lander).
        returns: ``(n,)`` each episode's return, the environment's own ``episode_return`` of
            the last info (where the info has none, the sum of the rewards).
        reward_sums: ``(n,)`` the sum of each episode's rewards (the return up to float
            rounding).
        lengths: ``(n,)`` each episode's length [control steps].
        actions: with ``record_actions``, ``(n, steps, act_dim)``: the actions as the policy
            gave them (NaN after an episode's end); else None.
        histories: with ``record``, arrays ``(steps + 1, n)`` (row 0 the reset, row k after
            step k, NaN after an episode's end) of the environment's ``quantities()`` (for the
            lander ``t``, ``y``, ``vy``, ``phi``, ``theta``, ``acc``, ``damping``,
            ``ratchet``; see ``VRDLanderVectorEnv.quantities``) and ``reward`` (0 at row 0);
            else None.
    """

    infos: list[dict[str, Any]]
    params: list[Any]
    returns: np.ndarray
    reward_sums: np.ndarray
    lengths: np.ndarray
    actions: np.ndarray | None = None
    histories: dict[str, np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.infos)


def _item(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def vector_env_class(env: str | type | None = None) -> type:
    """The native vector environment class of ``env``: a class as it is, a Gymnasium id through
    its ``vector_entry_point``, None the lander's."""
    if env is None:
        return VRDLanderVectorEnv
    if isinstance(env, type):
        return env
    entry = gym_spec(env).vector_entry_point
    if entry is None:
        raise ValueError(f"env = {env!r} has no vector_entry_point: episodes run on the "
                         "environment's native vector environment")
    cls = load_env_creator(entry) if isinstance(entry, str) else entry
    if not isinstance(cls, type):
        raise ValueError(f"env = {env!r}: its vector_entry_point is not a class")
    return cls


def rollout(
    policy: Policy | ArrayLike,
    config: AnyEnvConfig | None = None,
    *,
    params: Any = None,
    scenario: ScenarioLike | None = None,
    n_episodes: int | None = None,
    seed: int = 0,
    env: str | type | None = None,
    vector_env: Any = None,
    batch_size: int = 256,
    record: bool = False,
    record_actions: bool = False,
    parallel: bool | None = None,
) -> Rollout:
    """Run episodes of ``policy`` (a :class:`Policy`) or of an open-loop action schedule.

    Args:
        policy: a policy, or a schedule: an array ``(steps, act_dim)`` (every episode) or
            ``(n, steps, act_dim)`` (one per episode), one action per control step; an
            episode longer than its schedule repeats the last action.
        config: the environment's configuration (default: the environment's defaults); a
            policy's ``env_overrides`` are applied on top (:meth:`Policy.env_config`).
        params: the episodes' parameters instead of the domain's draws: one parameter set for
            every episode, or a sequence of ``n`` of them.
        scenario: a configuration and a seed together (instead of ``config`` and ``seed``).
        n_episodes: how many episodes (default: ``vector_env``'s sub-environments, else the
            length of ``params`` or the schedule's sequences, else 1).
        seed: episode ``i`` is seeded ``seed + i``.
        env: the vector environment class or its Gymnasium id (default: the lander's).
        vector_env: an environment of this kind to reuse, built with ``autoreset_mode=
            AutoresetMode.DISABLED`` and ``num_envs`` = the episodes (one batch); its
            configuration is used and ``config`` must be None.
        batch_size: episodes run side by side (the results do not depend on it).
        record: keep the per-step histories (see :class:`Rollout`).
        record_actions: keep the actions as given.
        parallel: the vector environment's ``parallel`` (None: by the batch size).

    A policy with ``needs_episode_parameters`` is told each batch's parameters and
    configuration (:meth:`Policy.plan`) after ``reset(n)``.
    """
    schedule: np.ndarray | None = None
    pol: Policy | None = None
    if isinstance(policy, Policy):
        pol = policy
    else:
        schedule = np.asarray(policy, dtype=np.float64)
        if schedule.ndim == 2:
            schedule = schedule[None]
        if schedule.ndim != 3 or schedule.shape[1] < 1 or schedule.shape[2] < 1:
            raise ValueError("an action schedule must have shape (steps, act_dim) or "
                             f"(n, steps, act_dim); got {np.shape(policy)}")
        if not np.all(np.isfinite(schedule)):
            raise ValueError("an action schedule must be finite")
    if scenario is not None:
        if config is not None:
            raise ValueError("give a scenario or a config, not both")
        config, seed = scenario.config, int(scenario.seed)
    if vector_env is not None:
        if config is not None:
            raise ValueError("give vector_env or config, not both (the environment carries "
                             "its configuration)")
        if vector_env.autoreset_mode is not AutoresetMode.DISABLED:
            raise ValueError("vector_env must be built with autoreset_mode="
                             "AutoresetMode.DISABLED")
        config = vector_env.config
    cls = vector_env_class(env)
    if vector_env is not None and pol is not None and \
            pol.env_config(vector_env.config).kwargs != vector_env.config.kwargs:
        raise ValueError(f"{pol.name} needs the settings {dict(pol.env_overrides)!r}, which "
                         "the given vector_env lacks")
    if pol is not None and (config is not None or pol.env_overrides):
        # the environment's own configuration class (the lander's EnvConfig by default)
        config = pol.env_config(config if config is not None else
                                getattr(cls, "config_class", EnvConfig)())

    per_episode = params is not None and isinstance(params, Sequence) and \
        not isinstance(params, str)
    if n_episodes is None:
        if vector_env is not None:
            n_episodes = int(vector_env.num_envs)
        elif per_episode:
            n_episodes = len(params)
        else:
            n_episodes = schedule.shape[0] if schedule is not None else 1
    n = int(n_episodes)
    if n < 1:
        raise ValueError(f"n_episodes = {n_episodes!r} must be at least 1")
    if per_episode and len(params) != n:
        raise ValueError(f"params holds {len(params)} parameter sets for {n} episodes")
    if schedule is not None and schedule.shape[0] not in (1, n):
        raise ValueError(f"the schedule holds {schedule.shape[0]} action sequences for {n} "
                         "episodes (give one, or one per episode)")
    if vector_env is not None and vector_env.num_envs != n:
        raise ValueError(f"vector_env has {vector_env.num_envs} sub-environments for {n} "
                         "episodes")
    if batch_size < 1:
        raise ValueError(f"batch_size = {batch_size!r} must be at least 1")

    parts: list[_Batch] = []
    for start in range(0, n, n if vector_env is not None else batch_size):
        m = min(batch_size if vector_env is None else n, n - start)
        venv = vector_env if vector_env is not None else cls(
            m, config=config, autoreset_mode=AutoresetMode.DISABLED, parallel=parallel)
        batch_params = params[start: start + m] if per_episode else params
        sched = None
        if schedule is not None:
            sched = schedule if schedule.shape[0] == 1 else schedule[start: start + m]
        parts.append(_run_batch(venv, pol, sched, m, seed + start, batch_params, record,
                                record_actions))
        if vector_env is None:
            venv.close()
    return _join(parts, record, record_actions)


@dataclass
class _Batch:
    infos: list[dict[str, Any]]
    params: list[Any]
    reward_sums: np.ndarray
    lengths: np.ndarray
    actions: list[np.ndarray]
    histories: dict[str, list[np.ndarray]]


def _run_batch(venv: Any, pol: Policy | None, schedule: np.ndarray | None, m: int, seed: int,
               params: Any, record: bool, record_actions: bool) -> _Batch:
    options = None if params is None else {"params": params}
    obs, _ = venv.reset(seed=seed, options=options)
    act_dim = int(np.prod(venv.single_action_space.shape))
    steps_of: np.ndarray | None = None
    if schedule is not None:
        if schedule.shape[2] != act_dim:
            raise ValueError(f"the schedule's actions have {schedule.shape[2]} components; the "
                             f"environment's have {act_dim}")
        # step-major and contiguous, so that each step's actions are one row without a copy
        steps_of = np.ascontiguousarray(np.broadcast_to(
            schedule.transpose(1, 0, 2), (schedule.shape[1], m, act_dim)))
    batch_params = list(venv.params)
    if pol is not None:
        pol.reset(m)
        if pol.needs_episode_parameters:
            pol.plan(batch_params, venv.config)
    done = np.zeros(m, dtype=np.bool_)
    infos: list[dict[str, Any] | None] = [None] * m
    sums = np.zeros(m)
    lengths = np.zeros(m, dtype=np.int64)
    actions: list[np.ndarray] = []
    hist: dict[str, list[np.ndarray]] = {}
    if record:
        for key, value in venv.quantities().items():
            hist[key] = [np.asarray(value, dtype=np.float64).copy()]
        hist["reward"] = [np.zeros(m)]
    k = 0
    finished = 0
    while finished < m:
        if steps_of is None:
            if pol is None:
                raise ValueError("an episode needs a policy or an action schedule")
            a = np.ascontiguousarray(
                np.asarray(pol.act(obs), dtype=np.float64).reshape(m, act_dim))
        else:
            a = steps_of[min(k, steps_of.shape[0] - 1)]
        if record_actions:
            actions.append(np.where(done[:, None], np.nan, a))
        obs, rew, term, trunc, info = venv.step(a)
        k += 1
        # an ended episode sits out the others' steps (disabled autoreset): reward 0, no flags
        sums += rew
        if record:
            for key, value in venv.quantities().items():
                hist[key].append(np.where(done, np.nan, value))
            hist["reward"].append(np.where(done, np.nan, rew))
        if info:  # the package's vector envs give infos only at an episode's end
            ended = term | trunc
            for i in np.flatnonzero(ended):
                infos[i] = {key: _item(v[i]) for key, v in info.items()
                            if not key.startswith("_")}
                lengths[i] = k
            finished += int(ended.sum())
            done |= ended
    ended_infos = [i for i in infos if i is not None]
    if len(ended_infos) != m:  # a vector env of another package that gives no final info
        raise ValueError("the vector environment gave no info at the end of an episode")
    return _Batch(ended_infos, batch_params, sums, lengths, actions, hist)


def join_rollouts(parts: Sequence[Rollout]) -> Rollout:
    """Rollouts of consecutive seeds as one (``rollout(..., n_episodes=a + b, seed=s)`` is the
    join of the rollouts of ``a`` episodes from ``s`` and ``b`` from ``s + a``): the episodes
    in order; the actions and histories padded with NaN to the longest part."""
    if not parts:
        raise ValueError("join_rollouts needs at least one rollout")
    if len(parts) == 1:
        return parts[0]
    out = Rollout([i for p in parts for i in p.infos], [x for p in parts for x in p.params],
                  np.concatenate([p.returns for p in parts]),
                  np.concatenate([p.reward_sums for p in parts]),
                  np.concatenate([p.lengths for p in parts]))
    actions = [p.actions for p in parts if p.actions is not None]
    if len(actions) == len(parts):
        steps = max(a.shape[1] for a in actions)
        out.actions = np.concatenate([
            np.pad(a, ((0, 0), (0, steps - a.shape[1]), (0, 0)), constant_values=np.nan)
            for a in actions])
    histories = [p.histories for p in parts if p.histories is not None]
    if len(histories) == len(parts):
        rows = max(len(h["reward"]) for h in histories)
        out.histories = {key: np.concatenate([
            np.pad(h[key], ((0, rows - len(h[key])), (0, 0)), constant_values=np.nan)
            for h in histories], axis=1) for key in histories[0]}
    return out


def _pad(rows: list[np.ndarray], length: int) -> np.ndarray:
    a = np.array(rows, dtype=np.float64)
    if a.shape[0] < length:
        a = np.concatenate([a, np.full((length - a.shape[0], *a.shape[1:]), np.nan)])
    return a


def _join(parts: list[_Batch], record: bool, record_actions: bool) -> Rollout:
    infos = [i for p in parts for i in p.infos]
    returns = np.array([float(i.get("episode_return", s)) for i, s in
                        zip(infos, np.concatenate([p.reward_sums for p in parts]),
                            strict=True)])
    out = Rollout(infos, [x for p in parts for x in p.params], returns,
                  np.concatenate([p.reward_sums for p in parts]),
                  np.concatenate([p.lengths for p in parts]))
    if record_actions:
        steps = max(len(p.actions) for p in parts)
        # (steps, m, act_dim) per batch -> (n, steps, act_dim)
        out.actions = np.concatenate([_pad(p.actions, steps).transpose(1, 0, 2)
                                      for p in parts])
    if record:
        rows = max(len(p.histories["reward"]) for p in parts)
        out.histories = {key: np.concatenate([_pad(p.histories[key], rows) for p in parts],
                                             axis=1) for key in parts[0].histories}
    return out

"""The evaluation benchmark: every policy on one fixed, seeded scenario suite.

::

    vrd-gym evaluate                                  # every policy, every scenario group
    vrd-gym evaluate --policies passive-vrd,constant-force,ppo --suite table5 --episodes 500
    vrd-gym evaluate --json                           # one JSON object on stdout
    vrd-gym evaluate --out results                    # also CSV, a Markdown report, figures

**The suite** (:data:`SUITE`) is fixed, seeds included, so every run of it gives the same
numbers. Its groups:

* ``nominal``: the Table 2 reference design dropped from Table 2's 0.5 m (one landing);
* ``table5``: the Table 5 ranges of chassis mass, gravity, ground stiffness and ground friction,
  drawn uniformly, at the 0.5 m drop; episode ``i`` is seeded ``1000 + i``;
* ``gravity``: the nominal drop under each gravity preset of :data:`vrd_gym.GRAVITY_PRESETS`;
* ``drop-height``: the nominal design dropped from 0.1 to 1 m; the passive VRD bottoms out from
  0.4 m on.

A randomised group runs ``--episodes`` landings; a deterministic case (nothing drawn) runs once,
since every episode of it is the same landing, and a deterministic group's statistics are over
its cases.

**Policies** (:func:`resolve_policies`): the passive baselines of :mod:`vrd_gym.baselines`, the
heuristic controllers of :mod:`vrd_gym.heuristics`, and trained stable-baselines3 agents: a
model file (``model.zip``, with ``vecnormalize.pkl`` and ``run.json`` beside it) or a folder
holding one. ``all`` is every baseline, heuristic and agent of the agents folder
(``agents/pretrained`` of the repository by default). stable-baselines3 is imported only when
an agent is evaluated. ``oracle`` (:class:`vrd_gym.oracle.OraclePolicy`, never part of ``all``)
is the trajectory-optimised bound of the damper and the ratchet: it is told each episode's
parameters (``set_episodes``) and runs the first ``max_episodes`` landings of a randomised
case (``--oracle-episodes``, 20 by default; its optimisations are cached on disk).

**Metrics** per policy and group (:func:`summarise`): the mean and standard deviation of the
return and of the peak deceleration over the drop's best possible deceleration
``v^2 / (2 Y_available)`` (the reward's normaliser), ``eta_E_eff`` (Eq 4 on the deceleration
history), the rebound height [m], the bottom-out and crash rates, the settling time [s since
touchdown; an episode that does not settle within the time limit counts as the limit] and the
settled rate; with the oracle evaluated, ``return_gap_to_oracle``: the mean over the episodes
both ran (a randomised case's first ones: the same seeds) of the policy's return minus the
oracle's (NaN without the oracle).
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .baselines import BASELINES, Policy
from .heuristics import HEURISTICS
from .jsonsafe import json_safe
from .params import GRAVITY_PRESETS

__all__ = [
    "DEFAULT_EPISODES",
    "METRICS",
    "SUITE",
    "AgentPolicy",
    "EpisodeBatch",
    "Evaluation",
    "Result",
    "Scenario",
    "ScenarioGroup",
    "add_arguments",
    "compare",
    "evaluate",
    "load_agent",
    "markdown_tables",
    "print_tables",
    "resolve_policies",
    "resolve_suite",
    "run_episodes",
    "run_from_args",
    "shipped_agents",
    "summarise",
    "to_json",
    "write_csv",
    "write_report",
]

#: Where ``all`` looks for shipped agents (a folder per agent holding ``model.zip``), relative
#: to the working directory: the repository's ``agents/pretrained``.
DEFAULT_AGENTS_DIR = Path("agents") / "pretrained"


# ======================================================================== the suite ==
@dataclass(frozen=True)
class Scenario:
    """One case of a scenario group: environment arguments and the seed of its first episode."""

    name: str
    env_kwargs: Mapping[str, Any]
    seed: int

    @property
    def randomised(self) -> bool:
        """True if its episodes differ (a domain draws parameters, or sensors are noisy)."""
        from .envs._config import EnvConfig  # noqa: PLC0415

        cfg = EnvConfig(**{k: (dict(v) if isinstance(v, Mapping) else v)
                           for k, v in self.env_kwargs.items()})
        return bool(cfg.domain.random_parameters) or cfg.sensor_noise is not None


@dataclass(frozen=True)
class ScenarioGroup:
    """A named group of scenarios, reported together (one table)."""

    name: str
    title: str
    scenarios: tuple[Scenario, ...]


#: The drop heights of the ``drop-height`` group [m].
DROP_HEIGHTS_M: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0)


def _suite() -> dict[str, ScenarioGroup]:
    def sc(name: str, kwargs: dict[str, Any], seed: int) -> Scenario:
        return Scenario(name, MappingProxyType(kwargs), seed)

    groups = [
        ScenarioGroup("nominal", "Nominal drop (Table 2, H = 0.5 m)", (sc("nominal", {}, 0),)),
        ScenarioGroup("table5", "Table 5 randomised domain (H = 0.5 m)",
                      (sc("table5", {"domain": "table5"}, 1000),)),
        ScenarioGroup("gravity", "Gravity presets (nominal drop)", tuple(
            sc(body, {"domain": {"gravity_m_s2": body}}, 2000) for body in GRAVITY_PRESETS)),
        ScenarioGroup("drop-height", "Drop heights (nominal design)", tuple(
            sc(f"H={h:g}m", {"drop_height": h}, 3000) for h in DROP_HEIGHTS_M)),
    ]
    return {g.name: g for g in groups}


#: The benchmark's scenario groups by name.
SUITE: Mapping[str, ScenarioGroup] = _suite()

#: Default episode count of a randomised group.
DEFAULT_EPISODES = 200

#: The metrics of a result (keys of ``Result.metrics``), with a label and a unit for reports.
METRICS: dict[str, tuple[str, str]] = {
    "return_mean": ("return", ""),
    "return_std": ("return, std", ""),
    "return_gap_to_oracle": ("return - oracle's, same episodes", ""),
    "peak_over_best_mean": ("peak / best", ""),
    "peak_over_best_std": ("peak / best, std", ""),
    "peak_deceleration_mean": ("peak deceleration", "m/s^2"),
    "eta_E_eff_mean": ("eta_E,eff", ""),
    "eta_E_eff_std": ("eta_E,eff, std", ""),
    "rebound_height_mean": ("rebound height", "m"),
    "rebound_height_std": ("rebound height, std", "m"),
    "bottom_out_rate": ("bottom-out rate", ""),
    "crash_rate": ("crash rate", ""),
    "settled_rate": ("settled rate", ""),
    "settle_time_mean": ("settling time", "s"),
    "settle_time_std": ("settling time, std", "s"),
}


# ======================================================================= the runner ==
@dataclass
class EpisodeBatch:
    """The outcome of a batch of episodes: one info dict (the last step's) per episode."""

    infos: list[dict[str, Any]]
    params: list[Any]
    histories: dict[str, np.ndarray] | None = None


def run_episodes(
    policy: Policy,
    n_episodes: int,
    *,
    seed: int,
    env_kwargs: Mapping[str, Any] | None = None,
    batch_size: int = 256,
    record: bool = False,
) -> EpisodeBatch:
    """Run ``n_episodes`` landings of ``policy``; episode ``i`` is seeded ``seed + i``.

    The episodes run side by side on :class:`~vrd_gym.envs.vector.VRDLanderVectorEnv` in
    batches of ``batch_size`` (each sub-environment runs exactly one episode), so the results
    do not depend on the batch size: episode ``i`` is the landing a single environment reset
    with ``seed + i`` gives. ``env_kwargs`` are the scenario's environment arguments; the
    policy's own (``policy.env_kwargs``) override them.

    With ``record=True`` the per-step histories of the episodes are kept (arrays of shape
    ``(steps + 1, n_episodes)``, NaN after an episode's end): ``t`` [s since touchdown],
    ``y`` [m], ``vy`` [m/s], ``phi`` [rad], ``theta`` [rad, the leg angle to the horizontal],
    ``acc`` [m/s^2, the chassis' y'' over the last step, up > 0], ``damping`` [N m s/rad, the
    commanded damping in force] and ``ratchet`` (0/1).
    """
    from .envs.vector import VRDLanderVectorEnv  # noqa: PLC0415 - keeps the import cheap

    if n_episodes < 1:
        raise ValueError(f"n_episodes = {n_episodes!r} must be at least 1")
    kwargs = {**(env_kwargs or {}), **policy.env_kwargs}
    infos: list[dict[str, Any]] = []
    params: list[Any] = []
    hist_parts: list[dict[str, np.ndarray]] = []
    for start in range(0, n_episodes, batch_size):
        n = min(batch_size, n_episodes - start)
        env = VRDLanderVectorEnv(n, **kwargs)
        obs, _ = env.reset(seed=seed + start)
        params.extend(env.params)
        policy.reset(n)
        set_episodes = getattr(policy, "set_episodes", None)
        if set_episodes is not None:  # a privileged policy (the oracle) is told the landings
            set_episodes(list(env.params), kwargs)
        done = np.zeros(n, dtype=np.bool_)
        batch_infos: list[dict[str, Any] | None] = [None] * n
        rec = _Recorder(env) if record else None
        if rec is not None:
            rec.add(obs, done)
        while not done.all():
            action = np.asarray(policy.act(obs), dtype=np.float64).reshape(n, 2)
            action[done] = 0.0  # finished landers are reset by the env and ignored
            obs, _, term, trunc, info = env.step(np.ascontiguousarray(action))
            ended = (term | trunc) & ~done
            for i in np.flatnonzero(ended):
                batch_infos[i] = {k: _item(v[i]) for k, v in info.items() if k[0] != "_"}
            if rec is not None:
                rec.add(obs, done)
            done |= ended
        infos.extend(batch_infos)  # type: ignore[arg-type]
        if rec is not None:
            hist_parts.append(rec.arrays())
        env.close()
    histories = _join_histories(hist_parts) if record else None
    return EpisodeBatch(infos, params, histories)


def _item(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


class _Recorder:
    def __init__(self, env: Any):
        from .envs import _step as S  # noqa: PLC0415

        self.env = env
        self.S = S
        self.rows: dict[str, list[np.ndarray]] = {
            k: [] for k in ("t", "y", "vy", "phi", "theta", "acc", "damping", "ratchet")
        }
        self.g = np.array([p.gravity_m_s2 for p in env.params])
        self.theta0 = np.array([p.rest_angle_rad for p in env.params])
        self.c_passive = np.array([p.effective_hinge_damping for p in env.params])

    def add(self, obs: np.ndarray, done: np.ndarray) -> None:
        S = self.S
        st = self.env.state
        nan = np.where(done, np.nan, 1.0)
        r = self.rows
        r["t"].append(obs[:, 8] * S.TIME_SCALE_S * nan)
        r["y"].append(st[:, 0] * nan)
        r["vy"].append(st[:, 1] * nan)
        r["phi"].append(st[:, 2] * nan)
        r["theta"].append((self.theta0 + st[:, 2]) * nan)
        first = not r["acc"]
        acc = np.zeros(len(done)) if first else obs[:, 2] * S.ACCEL_SCALE_M_S2 - self.g
        r["acc"].append(acc * nan)
        c_max = self.env.config.c_max
        r["damping"].append((obs[:, 7] * c_max + self.c_passive) * nan)
        r["ratchet"].append(obs[:, 6] * nan)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v, dtype=np.float64) for k, v in self.rows.items()}


def _join_histories(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    steps = max(p["t"].shape[0] for p in parts)
    out: dict[str, np.ndarray] = {}
    for key in parts[0]:
        cols = []
        for p in parts:
            a = p[key]
            if a.shape[0] < steps:
                a = np.vstack([a, np.full((steps - a.shape[0], a.shape[1]), np.nan)])
            cols.append(a)
        out[key] = np.hstack(cols)
    return out


def summarise(infos: Sequence[Mapping[str, Any]], *, settle_time_s: float = 0.1,
              time_limit_s: float = 1.5) -> dict[str, float]:
    """The benchmark's metrics (:data:`METRICS`) of a set of episodes' last-step infos.

    ``settle_time_s`` is the environment's ``settle_time``: a settled episode ends that long
    after its settling instant. An episode that never settles counts as ``time_limit_s``
    (the environment's time limit, 1.5 s by default), so the mean is a lower bound where the
    settled rate is below 1. ``eta_E_eff`` is averaged over the episodes that define it.
    """
    if not infos:
        raise ValueError("summarise needs at least one episode")

    def arr(key: str) -> np.ndarray:
        return np.array([float(i[key]) for i in infos], dtype=np.float64)

    def mean_std(x: np.ndarray) -> tuple[float, float]:
        x = x[np.isfinite(x)]
        if x.size == 0:
            return math.nan, math.nan
        return float(x.mean()), float(x.std())

    settled = arr("settled")
    settle = np.where(settled > 0, arr("duration") - settle_time_s, time_limit_s)
    out: dict[str, float] = {}
    for key, x in (("return", arr("episode_return")), ("peak_over_best", arr("peak_over_best")),
                   ("eta_E_eff", arr("eta_E_eff")), ("rebound_height", arr("rebound_height")),
                   ("settle_time", settle)):
        out[f"{key}_mean"], out[f"{key}_std"] = mean_std(x)
    out["peak_deceleration_mean"] = mean_std(arr("peak_deceleration"))[0]
    out["bottom_out_rate"] = float(arr("bottomed_out").mean())
    out["crash_rate"] = float(arr("crashed").mean())
    out["settled_rate"] = float(settled.mean())
    out["return_gap_to_oracle"] = math.nan  # set by evaluate() when the oracle ran
    return {k: out[k] for k in METRICS}

# ------------------------------------------------------------------ trained agents --
class AgentPolicy(Policy):
    """A trained stable-baselines3 model as a :class:`Policy` (deterministic actions).

    ``normalizer`` is the ``VecNormalize`` the model was trained behind (its observation
    statistics are applied, never updated), or None. ``env_kwargs`` are the environment
    arguments the model needs to see the observations it was trained on (e.g.
    ``observe_params``). ``action_repeat`` k: the model decides at the first step of an
    episode and every k steps after, and its action is held in between (a model trained with
    rl-zoo3's ``FrameSkip``). ``frame_stack`` n: the model sees its last n (normalised)
    observations side by side, zeros before the episode's first, as stable-baselines3's
    ``VecFrameStack`` gives them (rl-zoo3's ``frame_stack``).
    """

    kind = "agent"

    def __init__(self, model: Any, normalizer: Any = None, *, name: str = "agent",
                 env_kwargs: Mapping[str, Any] | None = None, description: str = "",
                 action_repeat: int = 1, frame_stack: int = 1):
        if action_repeat < 1:
            raise ValueError(f"action_repeat = {action_repeat!r} must be at least 1")
        if frame_stack < 1:
            raise ValueError(f"frame_stack = {frame_stack!r} must be at least 1")
        self.frame_stack = int(frame_stack)
        self._stack: np.ndarray | None = None
        self.model = model
        self.action_repeat = int(action_repeat)
        self._step = 0
        self._held: np.ndarray | None = None
        self.normalizer = normalizer
        self.name = name
        self.description = description
        self._env_kwargs = dict(env_kwargs or {})

    @property
    def env_kwargs(self) -> Mapping[str, Any]:
        return dict(self._env_kwargs)

    def reset(self, n: int = 1) -> None:
        self._step = 0
        self._held = None
        self._stack = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        held = self._held
        if held is None or self._step % self.action_repeat == 0 or \
                held.shape[:-1] != np.shape(obs)[:-1]:
            o = np.asarray(obs, dtype=np.float32)
            if self.normalizer is not None:
                o = self.normalizer.normalize_obs(o)
            if self.frame_stack > 1:
                o = self._stacked(o)
            action, _ = self.model.predict(o, deterministic=True)
            held = self._held = np.asarray(action, dtype=np.float64)
        self._step += 1
        return held.copy()

    def _stacked(self, o: np.ndarray) -> np.ndarray:
        d = o.shape[-1]
        stack = self._stack
        if stack is None or stack.shape[:-1] != o.shape[:-1]:
            stack = np.zeros((*o.shape[:-1], d * self.frame_stack), dtype=np.float32)
        else:
            stack = np.roll(stack, -d, axis=-1)
        stack[..., -d:] = o
        self._stack = stack
        return stack


#: Environment arguments of a trained agent's run that define what it observes and commands;
#: the evaluation gives them to the agent's environment (the scenario sets the rest).
AGENT_ENV_KEYS = ("action_mode", "observe_params", "c_min", "c_max", "ctrl_dt", "sim_dt",
                  "spring", "damped")


def _algo_of(model_path: Path) -> str:
    """``ppo`` or ``sac``, from ``run.json`` beside the model or the model file's metadata."""
    run = model_path.parent / "run.json"
    if run.is_file():
        algo = json.loads(run.read_text()).get("algo")
        if algo:
            return str(algo).lower()
    import zipfile  # noqa: PLC0415

    with zipfile.ZipFile(model_path) as zf:
        data = json.loads(zf.read("data"))
    module = str(data.get("policy_class", {}).get("__module__", ""))
    for algo in ("ppo", "sac", "td3", "a2c", "ddpg"):
        if f".{algo}." in module:
            return algo
    raise ValueError(f"{model_path}: cannot tell the algorithm; put a run.json with 'algo' "
                     "beside it")


def load_agent(path: str | Path, name: str | None = None) -> AgentPolicy:
    """A trained model as a policy: ``path`` is ``model.zip`` or a folder holding it.

    ``vecnormalize.pkl`` beside the model supplies the observation statistics; ``run.json``
    (written by ``python -m agents.train``) the algorithm and the environment arguments the
    agent was trained with (:data:`AGENT_ENV_KEYS`). Imports stable-baselines3.
    """
    import pickle  # noqa: PLC0415

    p = Path(path)
    model_path = p / "model.zip" if p.is_dir() else p
    if not model_path.is_file():
        raise ValueError(f"no model file at {model_path}")
    import torch  # noqa: PLC0415

    torch.set_num_threads(1)  # inference on small batches: threads only add overhead
    import stable_baselines3 as sb3  # noqa: PLC0415

    algo = _algo_of(model_path)
    cls = getattr(sb3, algo.upper(), None)
    if cls is None:
        raise ValueError(f"{model_path}: algorithm {algo!r} is not in stable-baselines3")
    model = cls.load(str(model_path), device="cpu")
    norm = None
    norm_path = model_path.parent / "vecnormalize.pkl"
    if norm_path.is_file():
        with open(norm_path, "rb") as fh:
            norm = pickle.load(fh)  # noqa: S301 - a file of the user's own training run
        norm.training = False
    env_kwargs: dict[str, Any] = {}
    repeat = stack = 1
    description = f"{algo.upper()} ({model_path})"
    run = model_path.parent / "run.json"
    if run.is_file():
        info = json.loads(run.read_text())
        env_kwargs = {k: v for k, v in (info.get("env_kwargs") or {}).items()
                      if k in AGENT_ENV_KEYS}
        repeat = int(info.get("action_repeat", 1))
        stack = int(info.get("frame_stack") or 1)
        steps = info.get("env_steps") or info.get("timesteps")
        if steps:
            given = env_kwargs.get("spring", "vrd")
            spring = "VRD" if given == "vrd" else given
            description = (f"{algo.upper()} on the {spring} spring, {int(steps):,} control "
                           f"steps, seed {info.get('seed')}"
                           + (f", acts every {repeat} steps" if repeat > 1 else ""))
    if name is None:
        folder = model_path.parent
        if model_path.name != "model.zip":
            name = model_path.stem
        else:  # agents.train's default layout is RUN/final/model.zip: name it after RUN
            name = folder.parent.name if folder.name == "final" else folder.name
    return AgentPolicy(model, norm, name=name, env_kwargs=env_kwargs, description=description,
                       action_repeat=repeat, frame_stack=stack)


def shipped_agents(agents_dir: str | Path | None = DEFAULT_AGENTS_DIR) -> dict[str, Path]:
    """The agents of ``agents_dir``: each sub-folder holding a ``model.zip``, by folder name."""
    if agents_dir is None:
        return {}
    d = Path(agents_dir)
    if not d.is_dir():
        return {}
    return {sub.name: sub for sub in sorted(d.iterdir()) if (sub / "model.zip").is_file()}


#: Names that stand for several policies.
POLICY_GROUPS = ("all", "baselines", "heuristics", "agents")


def resolve_policies(spec: str | Sequence[str],
                     agents_dir: str | Path | None = DEFAULT_AGENTS_DIR) -> list[Policy]:
    """Policies from names: a baseline, a heuristic, a shipped agent (a folder name of
    ``agents_dir``), a model path (``*.zip`` or a folder with ``model.zip``), a policy of your
    own as ``module:attribute`` (a :class:`~vrd_gym.baselines.Policy` or a zero-argument
    factory of one), or a group: ``all``, ``baselines``, ``heuristics``, ``agents``; and
    ``oracle`` (:class:`vrd_gym.oracle.OraclePolicy`, which optimises each landing: never part
    of ``all``). ``spec`` is a list or a comma-separated string. ValueError names a bad entry
    and lists the valid names.
    """
    names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec)]
    names = [n for n in names if n]
    if not names:
        raise ValueError("no policy given")
    agents = shipped_agents(agents_dir)
    out: list[Policy] = []
    seen: set[str] = set()

    def add(p: Policy) -> None:
        if p.name not in seen:
            seen.add(p.name)
            out.append(p)

    for name in names:
        if name in ("all", "baselines"):
            for b in BASELINES.values():
                add(b)
        if name in ("all", "heuristics"):
            for make in HEURISTICS.values():
                add(make())
        if name in ("all", "agents"):
            for agent_name, path in agents.items():
                add(load_agent(path, agent_name))
        if name in POLICY_GROUPS:
            continue
        if name == "oracle":
            from .oracle import OraclePolicy  # noqa: PLC0415

            add(OraclePolicy())
        elif name in BASELINES:
            add(BASELINES[name])
        elif name in HEURISTICS:
            add(HEURISTICS[name]())
        elif name in agents:
            add(load_agent(agents[name], name))
        elif name.endswith(".zip") or Path(name).is_dir():
            add(load_agent(name))
        elif ":" in name:
            add(_import_policy(name))
        else:
            valid = [*POLICY_GROUPS, "oracle", *BASELINES, *HEURISTICS, *agents]
            raise ValueError(f"unknown policy {name!r}; valid: {', '.join(valid)} "
                             "or a model file (.zip) or a folder holding model.zip")
    return out


def _import_policy(spec: str) -> Policy:
    import importlib  # noqa: PLC0415

    module, _, attr = spec.partition(":")
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot import policy {spec!r}: {exc}") from None
    if not isinstance(obj, Policy) and callable(obj):
        obj = obj()
    if not isinstance(obj, Policy):
        raise ValueError(f"{spec!r} is not a vrd_gym.baselines.Policy (nor a factory of one)")
    return obj


def resolve_suite(spec: str | Sequence[str]) -> list[ScenarioGroup]:
    """Scenario groups from names (a list or a comma-separated string) or ``all``."""
    names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec)]
    names = [n for n in names if n]
    if not names or "all" in names:
        return list(SUITE.values())
    bad = [n for n in names if n not in SUITE]
    if bad:
        raise ValueError(f"unknown scenario group {bad[0]!r}; valid: all, {', '.join(SUITE)}")
    return [SUITE[n] for n in dict.fromkeys(names)]


# ======================================================================= evaluation ==
@dataclass
class Result:
    """One policy on one scenario group: the group's metrics and each case's."""

    policy: str
    kind: str
    scenario: str
    n_episodes: int
    metrics: dict[str, float]
    cases: list[dict[str, Any]] = field(default_factory=list)
    description: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"policy": self.policy, "kind": self.kind, "scenario": self.scenario,
                "n_episodes": self.n_episodes, "metrics": dict(self.metrics),
                "cases": self.cases, "description": self.description}


@dataclass
class Evaluation:
    """Every result of a benchmark run, plus what is needed to report it."""

    results: list[Result]
    groups: list[ScenarioGroup]
    episodes: int
    wall_time_s: float
    histories: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    best_possible: dict[str, float] = field(default_factory=dict)

    def result(self, policy: str, scenario: str) -> Result | None:
        for r in self.results:
            if r.policy == policy and r.scenario == scenario:
                return r
        return None


def evaluate(
    policies: Sequence[Policy],
    groups: Sequence[ScenarioGroup] | None = None,
    *,
    episodes: int = DEFAULT_EPISODES,
    record_nominal: bool = False,
    progress: Callable[[str], None] | None = None,
) -> Evaluation:
    """Run every policy on every scenario of ``groups`` (default: the whole suite).

    ``episodes`` is the episode count of a randomised scenario; deterministic ones run once; a
    policy with a ``max_episodes`` attribute (the oracle) runs at most that many (the first
    ones: the same seeds). With ``record_nominal`` the time histories of the nominal drop are
    kept (for the figure). When an oracle (kind ``"oracle"``) was evaluated, every result and
    case gets ``return_gap_to_oracle`` (see :func:`_add_oracle_gaps`).
    """
    if episodes < 1:
        raise ValueError(f"episodes = {episodes!r} must be at least 1")
    groups = list(SUITE.values()) if groups is None else list(groups)
    t0 = time.perf_counter()
    ev = Evaluation([], groups, episodes, 0.0)
    for policy in policies:
        for group in groups:
            if progress is not None:
                progress(f"{policy.name} on {group.name}")
            all_infos: list[dict[str, Any]] = []
            cases = []
            for sc in group.scenarios:
                n = episodes if sc.randomised else 1
                cap = getattr(policy, "max_episodes", None)
                if cap is not None:
                    n = min(n, int(cap))
                record = record_nominal and group.name == "nominal"
                batch = run_episodes(policy, n, seed=sc.seed, env_kwargs=sc.env_kwargs,
                                     record=record)
                all_infos.extend(batch.infos)
                cases.append({"case": sc.name, "n_episodes": n,
                              "metrics": summarise(batch.infos),
                              "returns": [float(i["episode_return"]) for i in batch.infos]})
                if record and batch.histories is not None:
                    ev.histories[policy.name] = {k: v[:, 0] for k, v in batch.histories.items()}
                    ev.best_possible[sc.name] = batch.params[0].best_possible_deceleration_m_s2
            ev.results.append(Result(policy.name, policy.kind, group.name, len(all_infos),
                                     summarise(all_infos), cases, policy.description))
    _add_oracle_gaps(ev)
    ev.wall_time_s = time.perf_counter() - t0
    return ev


def _add_oracle_gaps(ev: Evaluation) -> None:
    """``return_gap_to_oracle`` of every result and case: the mean over the episodes both the
    policy and the oracle (the first result of kind ``"oracle"`` on the group) ran, case by
    case (the first ones of a randomised case: the same seeds), of the policy's return minus
    the oracle's; NaN where the oracle did not run. A group's gap is the mean over all its
    paired episodes."""
    from .oracle import return_gap  # noqa: PLC0415

    for r in ev.results:
        oracle = next((o for o in ev.results if o.kind == "oracle" and o.scenario == r.scenario),
                      None)
        ref = {c["case"]: c.get("returns", []) for c in oracle.cases} if oracle else {}
        diffs: list[float] = []
        for c in r.cases:
            mine, theirs = c.get("returns", []), ref.get(c["case"], [])
            c["metrics"]["return_gap_to_oracle"] = return_gap(mine, theirs)
            k = min(len(mine), len(theirs))
            diffs.extend(float(a) - float(b) for a, b in zip(mine[:k], theirs[:k]))
        r.metrics["return_gap_to_oracle"] = float(np.mean(diffs)) if diffs else math.nan


#: The metrics of the comparison, and whether higher is better.
COMPARED: dict[str, bool] = {
    "return_mean": True,
    "peak_over_best_mean": False,
    "eta_E_eff_mean": True,
    "rebound_height_mean": False,
    "bottom_out_rate": False,
    "settle_time_mean": False,
}


def compare(ev: Evaluation, scenario: str = "table5",
            agent: str | None = None) -> dict[str, Any] | None:
    """An agent (by default the best: highest mean return on ``scenario``) against every
    passive baseline and heuristic.

    Returns ``{"scenario", "agent", "beats_all", "agent_metrics", "rows": [{"policy", "kind",
    "delta": {metric: agent - other}}]}`` or None when no agent was evaluated on ``scenario``.
    """
    rows = [r for r in ev.results if r.scenario == scenario]
    agents = [r for r in rows if r.kind == "agent" and (agent is None or r.policy == agent)]
    if not agents:
        return None
    best = max(agents, key=lambda r: r.metrics["return_mean"])
    others = [r for r in rows if r is not best and r.kind not in ("agent", "oracle")]
    table = []
    for r in others:
        delta = {k: best.metrics[k] - r.metrics[k] for k in COMPARED}
        table.append({"policy": r.policy, "kind": r.kind, "delta": delta})
    beats = all(best.metrics["return_mean"] > r.metrics["return_mean"] for r in others)
    return {"scenario": scenario, "agent": best.policy, "best": agent is None,
            "beats_all": beats,
            "agent_metrics": {k: best.metrics[k] for k in COMPARED}, "rows": table}


# ========================================================================== outputs ==
def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    return list(obj) if isinstance(obj, tuple) else obj


def to_json(ev: Evaluation) -> dict[str, Any]:
    """The evaluation as one JSON-ready object: ``{"results": [...], "suite": ..., ...}``."""
    suite = {g.name: {"title": g.title, "cases": [
        {"case": s.name, "env_kwargs": _plain(s.env_kwargs), "seed": s.seed,
         "randomised": s.randomised} for s in g.scenarios]} for g in ev.groups}
    return json_safe({
        "results": [r.to_dict() for r in ev.results],
        "suite": suite,
        "episodes": ev.episodes,
        "comparison": compare(ev),
        "comparisons": [compare(ev, agent=name) for name in dict.fromkeys(
            r.policy for r in ev.results if r.kind == "agent" and r.scenario == "table5")],
        "wall_time_s": round(ev.wall_time_s, 2),
    })


def _fmt(x: float, digits: int = 2, scale: float = 1.0) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x * scale:.{digits}f}"


#: Columns of the tables: header, formatter of a metrics dict.
_COLUMNS: list[tuple[str, Callable[[dict[str, float]], str]]] = [
    ("return", lambda m: f"{_fmt(m['return_mean'], 3)} ± {_fmt(m['return_std'], 2)}"),
    ("Δ oracle", lambda m: _signed(m["return_gap_to_oracle"], 3)),
    ("peak / best", lambda m: f"{_fmt(m['peak_over_best_mean'])} ± "
                              f"{_fmt(m['peak_over_best_std'])}"),
    ("η_E,eff", lambda m: f"{_fmt(m['eta_E_eff_mean'], 3)} ± {_fmt(m['eta_E_eff_std'], 2)}"),
    ("rebound [mm]", lambda m: f"{_fmt(m['rebound_height_mean'], 1, 1e3)} ± "
                               f"{_fmt(m['rebound_height_std'], 1, 1e3)}"),
    ("bottom-out", lambda m: f"{_fmt(m['bottom_out_rate'], 0, 100)} %"),
    ("settle [ms]", lambda m: f"{_fmt(m['settle_time_mean'], 0, 1e3)}"),
    ("settled", lambda m: f"{_fmt(m['settled_rate'], 0, 100)} %"),
]


def _group_rows(ev: Evaluation, group: str) -> list[Result]:
    return [r for r in ev.results if r.scenario == group]


def _table_title(title: str, rows: Sequence[Result]) -> str:
    """A group table's title: the largest episode count, and how many the oracle ran if
    fewer."""
    n = max(r.n_episodes for r in rows)
    text = f"{title}: {n} episode{'s' if n != 1 else ''} per policy"
    fewer = [r.n_episodes for r in rows if r.kind == "oracle" and r.n_episodes < n]
    if fewer:
        text += f" (oracle: the first {fewer[0]}; Δ oracle over those)"
    return text


def _best_return(rows: Sequence[Result]) -> float:
    """The best mean return of a table's rows, the oracle's aside (a bound, not a contender;
    its mean is over fewer episodes)."""
    pool = [r for r in rows if r.kind != "oracle"] or list(rows)
    return max(r.metrics["return_mean"] for r in pool)


def print_tables(ev: Evaluation, console: Any = None) -> None:
    """One rich table per scenario group, then the comparison of the best agent."""
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    from rich.markup import escape  # noqa: PLC0415

    console = console or Console(width=180)
    for group in ev.groups:
        rows = _group_rows(ev, group.name)
        if not rows:
            continue
        table = Table(title=_table_title(group.title, rows), title_justify="left")
        table.add_column("policy", justify="left", no_wrap=True)
        table.add_column("kind", justify="left")
        for head, _ in _COLUMNS:
            table.add_column(escape(head), justify="right", no_wrap=True)
        best = _best_return(rows)
        for r in rows:
            cells = [fmt(r.metrics) for _, fmt in _COLUMNS]
            style = "bold" if r.metrics["return_mean"] == best and r.kind != "oracle" \
                else None
            table.add_row(r.policy, r.kind, *cells, style=style)
        console.print(table)
    cmp = compare(ev)
    if cmp is not None:
        table = Table(title=_comparison_text(cmp), title_justify="left")
        heads = ["policy", "kind", "Δ return", "Δ peak / best", "Δ η_E,eff", "Δ rebound [mm]",
                 "Δ bottom-out [pp]", "Δ settle [ms]"]
        for k, head in enumerate(heads):
            table.add_column(escape(head), justify="left" if k < 2 else "right", no_wrap=True)
        for row in cmp["rows"]:
            table.add_row(row["policy"], row["kind"], *_delta_cells(row["delta"]))
        console.print(table)


def _delta_cells(d: Mapping[str, float]) -> list[str]:
    return [f"{d['return_mean']:+.3f}", f"{d['peak_over_best_mean']:+.3f}",
            _signed(d["eta_E_eff_mean"], 3), f"{d['rebound_height_mean'] * 1e3:+.1f}",
            f"{d['bottom_out_rate'] * 100:+.0f}", f"{d['settle_time_mean'] * 1e3:+.0f}"]


def _comparison_text(cmp: dict[str, Any]) -> str:
    verdict = "beats every passive baseline and heuristic" if cmp["beats_all"] else \
        "does NOT beat every passive baseline and heuristic"
    m = cmp["agent_metrics"]
    who = "the best agent" if cmp.get("best", True) else "the agent"
    return (f"On {cmp['scenario']}, {who} ({cmp['agent']}, return "
            f"{m['return_mean']:.3f}) {verdict} on mean return; differences agent - policy "
            "(positive Δ return and Δ η_E,eff, negative Δ peak/best, rebound, bottom-out and "
            "settle are in the agent's favour):")


def _comparison_markdown(cmp: dict[str, Any]) -> list[str]:
    lines = [_comparison_text(cmp), "",
             "| policy | kind | Δ return | Δ peak/best | Δ η_E,eff | Δ rebound [mm] | "
             "Δ bottom-out [pp] | Δ settle [ms] |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for row in cmp["rows"]:
        lines.append(f"| {row['policy']} | {row['kind']} | "
                     + " | ".join(_delta_cells(row["delta"])) + " |")
    return lines


def _signed(x: float, digits: int) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:+.{digits}f}"


def markdown_tables(ev: Evaluation) -> list[str]:
    """The tables of :func:`print_tables` in Markdown."""
    lines: list[str] = []
    for group in ev.groups:
        rows = _group_rows(ev, group.name)
        if not rows:
            continue
        lines += [f"### {_table_title(group.title, rows)}", "",
                  "| policy | kind | " + " | ".join(h for h, _ in _COLUMNS) + " |",
                  "|---|---|" + "---:|" * len(_COLUMNS)]
        best = _best_return(rows)
        for r in rows:
            name = f"**{r.policy}**" if r.metrics["return_mean"] == best and \
                r.kind != "oracle" else r.policy
            lines.append(f"| {name} | {r.kind} | "
                         + " | ".join(fmt(r.metrics) for _, fmt in _COLUMNS) + " |")
        lines.append("")
    return lines


def write_csv(ev: Evaluation, out: Path) -> list[Path]:
    """``results.csv`` (policy x group) and ``cases.csv`` (policy x case)."""
    keys = list(METRICS)
    p1, p2 = out / "results.csv", out / "cases.csv"
    with open(p1, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "kind", "scenario", "n_episodes", *keys])
        for r in ev.results:
            w.writerow([r.policy, r.kind, r.scenario, r.n_episodes,
                        *(r.metrics[k] for k in keys)])
    with open(p2, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["policy", "kind", "scenario", "case", "n_episodes", *keys])
        for r in ev.results:
            for c in r.cases:
                w.writerow([r.policy, r.kind, r.scenario, c["case"], c["n_episodes"],
                            *(c["metrics"][k] for k in keys)])
    return [p1, p2]


def _plt() -> Any:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


_KIND_COLOURS = {"passive": "0.6", "heuristic": "C0", "agent": "C3", "oracle": "black"}
_BAR_METRICS = [
    ("return_mean", "return_std", "return (higher is better)", 1.0),
    ("peak_over_best_mean", "peak_over_best_std", "peak deceleration / best possible", 1.0),
    ("eta_E_eff_mean", "eta_E_eff_std", "η_E,eff", 1.0),
    ("rebound_height_mean", "rebound_height_std", "rebound height [mm]", 1e3),
    ("bottom_out_rate", None, "bottom-out rate [%]", 100.0),
    ("settle_time_mean", "settle_time_std", "settling time [ms]", 1e3),
]


def plot_bars(ev: Evaluation, group: str, path: Path) -> Path | None:
    """Bar charts of the metrics per policy on one group (error bars: one standard deviation
    over the group's episodes)."""
    rows = _group_rows(ev, group)
    if not rows:
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5))
    names = [r.policy for r in rows]
    colours = [_KIND_COLOURS.get(r.kind, "C1") for r in rows]
    y = np.arange(len(rows))
    for ax, (key, std, label, scale) in zip(axes.flat, _BAR_METRICS):
        vals = np.array([r.metrics[key] for r in rows], dtype=float) * scale
        err = (np.array([r.metrics[std] for r in rows], dtype=float) * scale) if std else None
        ax.barh(y, np.nan_to_num(vals), xerr=err, color=colours, alpha=0.9,
                error_kw={"lw": 0.8, "alpha": 0.6})
        ax.set_yticks(y)
        ax.set_yticklabels(names if ax in axes[:, 0] else [""] * len(names), fontsize=8)
        ax.invert_yaxis()
        ax.set_title(label, fontsize=10)
        ax.grid(axis="x", alpha=0.3)
    title = next((g.title for g in ev.groups if g.name == group), group)
    legend = "grey passive, blue heuristic, red agent" + (
        ", black oracle" if any(r.kind == "oracle" for r in rows) else "")
    fig.suptitle(f"{title}: {legend}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _colours(plt: Any, kinds: Sequence[str]) -> list[Any]:
    """Greys and blues for the passive designs, warm colours for the heuristics, strong
    distinct colours for the agents, so that each kind reads as a family."""
    palettes = {
        "passive": [plt.get_cmap("Blues")(0.35 + 0.6 * i / 9) for i in range(10)],
        "heuristic": [plt.get_cmap("tab10")(i) for i in (1, 2, 4, 5, 6, 8, 9)],
        "agent": ["crimson", "darkgreen", "darkviolet", "darkgoldenrod", "teal"],
        "oracle": ["black", "dimgrey"],
    }
    used = {k: 0 for k in palettes}
    out = []
    for kind in kinds:
        pal = palettes.get(kind, palettes["heuristic"])
        out.append(pal[used.get(kind, 0) % len(pal)])
        used[kind] = used.get(kind, 0) + 1
    return out


def plot_nominal_histories(ev: Evaluation, path: Path) -> Path | None:
    """ÿ_G and the leg angle against time for every policy on the nominal drop, with the
    theoretical best (the constant deceleration that stops the drop in the full stroke)."""
    if not ev.histories:
        return None
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(11, 9))
    kinds = {r.policy: r.kind for r in ev.results}
    styles = {"passive": ":", "heuristic": "--", "agent": "-", "oracle": "-."}
    t_end = 0.0
    colours = _colours(plt, [kinds.get(name, "") for name in ev.histories])
    for k, (name, h) in enumerate(ev.histories.items()):
        t = h["t"]
        keep = np.isfinite(t) & (t <= 0.3)
        t_end = max(t_end, float(np.nanmax(t[keep])) if keep.any() else 0.0)
        kind = kinds.get(name, "")
        lw = {"agent": 2.0, "heuristic": 1.4, "oracle": 2.0}.get(kind, 0.9)
        colour = colours[k]
        ax1.plot(t[keep] * 1e3, h["acc"][keep], ls=styles.get(kind, "-"), lw=lw, color=colour,
                 label=f"{name} ({kind})")
        ax2.plot(t[keep] * 1e3, np.degrees(h["theta"][keep]), ls=styles.get(kind, "-"), lw=lw,
                 color=colour)
    best = ev.best_possible.get("nominal")
    if best is not None:
        ax1.axhline(best, color="k", lw=1.4,
                    label=f"theoretical best v²/(2 Y), full stroke: {best:.1f} m/s²")
    ax1.set_ylabel(r"$\ddot y_G$ [m/s$^2$] (mean over each 1 ms step)")
    ax2.set_ylabel("leg angle θ [deg]")
    ax2.set_xlabel("time since touchdown [ms]")
    ax1.legend(fontsize=7, ncol=3)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle("Nominal drop (Table 2, H = 0.5 m): every policy (dotted passive, dashed "
                 "heuristic, solid agent, dash-dotted oracle)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_drop_sweep(ev: Evaluation, path: Path) -> Path | None:
    """Return and peak/best against the drop height, one line per policy."""
    rows = _group_rows(ev, "drop-height")
    if not rows:
        return None
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    styles = {"passive": ":", "heuristic": "--", "agent": "-", "oracle": "-."}
    colours = _colours(plt, [r.kind for r in rows])
    for k, r in enumerate(rows):
        h = [float(c["case"][2:-1]) for c in r.cases]
        kw = {"ls": styles.get(r.kind, "-"), "marker": "o", "ms": 3, "color": colours[k],
              "lw": {"agent": 2.0, "heuristic": 1.4, "oracle": 2.0}.get(r.kind, 0.9)}
        ax1.plot(h, [c["metrics"]["return_mean"] for c in r.cases], label=r.policy, **kw)
        ax2.plot(h, [c["metrics"]["peak_over_best_mean"] for c in r.cases], **kw)
    ax1.set_ylabel("return")
    ax2.set_ylabel("peak deceleration / best possible")
    for ax in (ax1, ax2):
        ax.set_xlabel("drop height H [m]")
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7, ncol=2)
    fig.suptitle("Drop-height sweep (nominal design)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(ev: Evaluation, out: str | Path, command: str = "vrd-gym evaluate") -> Path:
    """CSV files, figures, ``results.json`` and ``REPORT.md`` into ``out``; returns the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(ev, out)
    (out / "results.json").write_text(json.dumps(to_json(ev), indent=1, allow_nan=False) + "\n")
    figures: list[tuple[str, Path | None]] = []
    figures.append(("Nominal drop, every policy", plot_nominal_histories(
        ev, out / "nominal_time_histories.png")))
    for g in ev.groups:
        figures.append((f"{g.title}: metrics per policy",
                        plot_bars(ev, g.name, out / f"bars_{g.name}.png")))
    figures.append(("Drop-height sweep", plot_drop_sweep(ev, out / "drop_height_sweep.png")))
    lines = ["# Evaluation benchmark", "",
             f"Produced by `{command}` in {ev.wall_time_s:.0f} s. Randomised groups: "
             f"{ev.episodes} episodes per policy; deterministic cases run once. Return: minus "
             "(peak/best + rebound/stroke + bottomed out + 10 crashed); peak/best: the peak "
             "deceleration over the drop's best possible deceleration v²/(2 Y_available); "
             "settle: time from touchdown to settling (an episode that does not settle counts "
             "as the 1.5 s limit); Δ oracle: the return minus the oracle's on the same "
             "episodes (those both ran; n/a without the oracle); ± one standard deviation over "
             "the group's episodes.", ""]
    cmp = compare(ev)
    if cmp is not None:
        lines += ["## Headline: the best agent against every other policy", ""]
        lines += _comparison_markdown(cmp) + [""]
        others = [r.policy for r in ev.results
                  if r.kind == "agent" and r.scenario == cmp["scenario"]
                  and r.policy != cmp["agent"]]
        for name in others:
            lines += [f"### {name} against the baselines and heuristics", ""]
            lines += _comparison_markdown(compare(ev, cmp["scenario"], name)) + [""]
    lines += ["## Tables", ""] + markdown_tables(ev)
    lines += ["## Policies", "", "| policy | kind | description |", "|---|---|---|"]
    seen: set[str] = set()
    for r in ev.results:
        if r.policy not in seen:
            seen.add(r.policy)
            lines.append(f"| {r.policy} | {r.kind} | {r.description} |")
    lines += ["", "## Suite", ""]
    for g in ev.groups:
        cases = ", ".join(f"{s.name} (seed {s.seed}" + (", randomised)" if s.randomised
                                                        else ")") for s in g.scenarios)
        lines.append(f"* `{g.name}`: {g.title}: {cases}")
    lines += ["", "## Figures", ""]
    for title, path in figures:
        if path is not None:
            lines.append(f"![{title}]({path.name})")
    lines += ["", "Per-case numbers: `cases.csv`; everything: `results.json`.", ""]
    report = out / "REPORT.md"
    report.write_text("\n".join(lines))
    return report


# ===================================================================== command line ==
def add_arguments(parser: Any) -> None:
    """The options of ``vrd-gym evaluate`` and ``python -m agents.evaluate``."""
    parser.add_argument("--policies", default="all", metavar="LIST",
                        help="comma-separated policy names, model files, or all, baselines, "
                             "heuristics, agents (default all)")
    parser.add_argument("--suite", default="all", metavar="GROUP",
                        help=f"scenario group(s): all or {', '.join(SUITE)} (default all)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, metavar="N",
                        help=f"episodes of a randomised group (default {DEFAULT_EPISODES})")
    parser.add_argument("--agents-dir", default=str(DEFAULT_AGENTS_DIR), metavar="DIR",
                        help="where the shipped agents are (default agents/pretrained)")
    from .oracle import DEFAULT_ORACLE_EPISODES  # noqa: PLC0415

    parser.add_argument("--oracle-episodes", type=int, default=DEFAULT_ORACLE_EPISODES,
                        metavar="N",
                        help="episodes of a randomised group the oracle runs, the first ones "
                             f"(default {DEFAULT_ORACLE_EPISODES}; each is an optimisation, "
                             "cached)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", metavar="DIR", help="write CSV, REPORT.md and figures here")


def run_from_args(args: Any, command: str = "vrd-gym evaluate") -> int:
    """Run the benchmark from parsed :func:`add_arguments` options; raises ValueError on a bad
    option value (with the option's name)."""
    import sys  # noqa: PLC0415

    if args.episodes < 1:
        raise ValueError(f"--episodes: must be at least 1; got {args.episodes}")
    if args.oracle_episodes < 1:
        raise ValueError(f"--oracle-episodes: must be at least 1; got {args.oracle_episodes}")
    try:
        groups = resolve_suite(args.suite)
    except ValueError as exc:
        raise ValueError(f"--suite: {exc}") from None
    try:
        policies = resolve_policies(args.policies, args.agents_dir)
    except ValueError as exc:
        raise ValueError(f"--policies: {exc}") from None
    for p in policies:
        if p.kind == "oracle" and hasattr(p, "max_episodes"):
            p.max_episodes = args.oracle_episodes
    log = (lambda msg: print(msg, file=sys.stderr)) if args.json else None
    ev = evaluate(policies, groups, episodes=args.episodes,
                  record_nominal=args.out is not None, progress=log)
    if args.json:
        print(json.dumps(to_json(ev), allow_nan=False))
    else:
        print_tables(ev)
    if args.out:
        report = write_report(ev, args.out, command)
        print(f"wrote {report} (with CSV, JSON and figures)", file=sys.stderr if args.json
              else sys.stdout)
    return 0

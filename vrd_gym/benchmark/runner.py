"""The benchmark's runner: every policy on every scenario of a suite, one :func:`rollout` per
case, and the results as data (:class:`Evaluation`).

A randomised case runs ``episodes`` landings (seeds ``seed, seed + 1, ...``); a deterministic
case runs once; a policy with ``max_episodes`` (the oracle) runs at most that many (the first
ones: the same seeds). Every result keeps its episodes' records, so that every comparison and
every normalised score is over the same landings.

The work is a list of tasks, each a batch of at most ``task_episodes`` consecutive landings of
one policy on one case (one :func:`rollout`, a batched vector-environment call), run by a
:mod:`~vrd_gym.benchmark.backend` (this process by default, or Ray) and joined back in the
order of the seeds: every landing keeps its seed and every task is the same computation
wherever it runs, so the per-episode records are the same arrays whichever backend runs the
tasks (for the passive designs, the heuristics and the oracle whatever the split, too). The
oracle's landings are optimised first, one task each (an optimisation is thousands of batched
episodes), and the oracle then replays them.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..envs import AnyEnvConfig, EnvConfig
from ..params import LanderParams
from ..policies import Policy, Rollout, join_rollouts, rollout
from ..policies.episodes import vector_env_class
from ..policies.oracle import (
    DEFAULT_ORACLE_EPISODES,
    OraclePolicy,
    OracleResult,
    OracleSettings,
    cache_dir,
    oracle_key,
    oracle_schedule,
    oracle_schedules,
)
from ..policies.oracle.cache import load, store
from .backend import Backend, LocalBackend
from .stats import EPISODE_FIELDS, normalised_score, return_gap, summarise
from .suite import DEFAULT_EPISODES, SUITES, ScenarioGroup, Suite

__all__ = ["TASK_EPISODES", "Case", "Evaluation", "Result", "evaluate", "oracle_results",
           "oracle_suite"]

#: Landings of one task of :func:`evaluate` (one rollout): the rollout's own batch, so that the
#: tasks are the batches a single rollout of the case would run. A trained agent's network
#: (torch) may round its last bits differently for a batch of another size (below 16 rows, as
#: measured), so the split is part of a run's definition: every backend uses the same.
TASK_EPISODES = 256


@dataclass
class Case:
    """One policy on one case of a group: its episodes' records and their metrics."""

    case: str
    n_episodes: int
    metrics: dict[str, float]
    records: dict[str, np.ndarray]

    @property
    def returns(self) -> list[float]:
        return [float(x) for x in self.records["return"]]

    def to_dict(self) -> dict[str, Any]:
        return {"case": self.case, "n_episodes": self.n_episodes, "metrics": dict(self.metrics),
                "returns": self.returns}


@dataclass
class Result:
    """One policy on one scenario group: the group's metrics, each case's, and the policy's
    normalised score on the group (see :mod:`vrd_gym.benchmark.stats`)."""

    policy: str
    kind: str
    scenario: str
    n_episodes: int
    metrics: dict[str, float]
    cases: list[Case] = field(default_factory=list)
    description: str = ""
    leg: str = ""
    normalised_score: float = math.nan
    normalised_score_ci: tuple[float, float] = (math.nan, math.nan)
    normalised_episodes: int = 0
    normalised_note: str = ""

    def case(self, name: str) -> Case:
        return next(c for c in self.cases if c.case == name)

    def to_dict(self) -> dict[str, Any]:
        return {"policy": self.policy, "kind": self.kind, "scenario": self.scenario,
                "n_episodes": self.n_episodes, "leg": self.leg,
                "normalised_score": self.normalised_score,
                "normalised_score_ci_low": self.normalised_score_ci[0],
                "normalised_score_ci_high": self.normalised_score_ci[1],
                "normalised_episodes": self.normalised_episodes,
                "metrics": dict(self.metrics), "cases": [c.to_dict() for c in self.cases],
                "description": self.description}


@dataclass
class Evaluation:
    """Every result of a benchmark run, plus what is needed to report it."""

    results: list[Result]
    groups: list[ScenarioGroup]
    episodes: int
    wall_time_s: float
    suite: Suite = field(default_factory=lambda: SUITES["vrd"])
    histories: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    best_possible: dict[str, float] = field(default_factory=dict)

    def result(self, policy: str, scenario: str) -> Result | None:
        for r in self.results:
            if r.policy == policy and r.scenario == scenario:
                return r
        return None

    def group_results(self, scenario: str) -> list[Result]:
        return [r for r in self.results if r.scenario == scenario]

    def frame(self) -> Any:
        """The results as a tidy pandas DataFrame: one row per policy and group (pandas is an
        optional dependency, the ``report`` extra)."""
        import pandas as pd  # noqa: PLC0415

        rows = []
        for r in self.results:
            rows.append({"policy": r.policy, "kind": r.kind, "scenario": r.scenario,
                         "n_episodes": r.n_episodes, **r.metrics, "leg": r.leg,
                         "normalised_score": r.normalised_score,
                         "normalised_score_ci_low": r.normalised_score_ci[0],
                         "normalised_score_ci_high": r.normalised_score_ci[1]})
        return pd.DataFrame(rows)

    def episodes_frame(self) -> Any:
        """Every episode as a row of a pandas DataFrame: policy, group, case, episode index
        and the records' quantities (:data:`~vrd_gym.benchmark.stats.EPISODE_FIELDS`)."""
        import pandas as pd  # noqa: PLC0415

        parts = []
        for r in self.results:
            for c in r.cases:
                d = {"policy": r.policy, "kind": r.kind, "scenario": r.scenario,
                     "case": c.case, "episode": np.arange(c.n_episodes)}
                d.update({k: c.records[k] for k in EPISODE_FIELDS})
                parts.append(pd.DataFrame(d))
        return pd.concat(parts, ignore_index=True)


def evaluate(
    policies: Sequence[Policy],
    groups: Sequence[ScenarioGroup] | None = None,
    *,
    suite: Suite | str = "vrd",
    episodes: int = DEFAULT_EPISODES,
    record_nominal: bool = False,
    progress: Callable[[str], None] | None = None,
    backend: Backend | None = None,
    task_episodes: int = TASK_EPISODES,
) -> Evaluation:
    """Run every policy on every scenario of ``groups`` (default: the whole ``suite``).

    ``episodes`` is the episode count of a randomised scenario; deterministic ones run once; a
    policy's ``max_episodes`` caps it (the first ones: the same seeds). With
    ``record_nominal`` the time histories of the ``nominal`` group are kept (for the figure).
    Every result then gets ``return_gap_to_oracle`` (against the suite's reference oracle
    where it ran; NaN elsewhere) and its normalised score (NaN where the oracle of the
    policy's leg did not run).

    ``backend`` runs the tasks (:class:`~vrd_gym.benchmark.backend.LocalBackend` by default),
    each at most ``task_episodes`` landings of one policy on one case; the results do not
    depend on the backend (see :data:`TASK_EPISODES` for the split).
    """
    if episodes < 1:
        raise ValueError(f"episodes = {episodes!r} must be at least 1")
    if task_episodes < 1:
        raise ValueError(f"task_episodes = {task_episodes!r} must be at least 1")
    if isinstance(suite, str):
        if suite not in SUITES:
            raise ValueError(f"unknown suite {suite!r}; valid: {', '.join(SUITES)}")
        suite = SUITES[suite]
    backend = backend or LocalBackend()
    groups = list(suite.groups.values()) if groups is None else list(groups)
    env_class = vector_env_class(suite.env_id)
    t0 = time.perf_counter()
    ev = Evaluation([], groups, episodes, 0.0, suite)

    def n_of(policy: Policy, sc: Any) -> int:
        n = episodes if sc.randomised else 1
        return n if policy.max_episodes is None else min(n, int(policy.max_episodes))

    # the oracles' landings first, one task each; the oracle then replays them
    for policy in policies:
        landings = [(sc.config, sc.seed, n_of(policy, sc)) for g in groups
                    for sc in g.scenarios]
        if isinstance(policy, OraclePolicy):
            _prepare_oracle(policy, landings, env_class, backend, progress)
        elif hasattr(policy, "prepare_landings"):  # another environment's oracle
            policy.prepare_landings(landings, env_class, backend, progress)
    # one task per batch of landings of a policy on a case: (policy, case) -> its tasks' slots
    tasks: list[tuple[Any, ...]] = []
    slots: dict[tuple[int, str, str], list[int]] = {}
    for pi, policy in enumerate(policies):
        for group in groups:
            for sc in group.scenarios:
                n = n_of(policy, sc)
                record = record_nominal and group.name == "nominal"
                for start in range(0, n, task_episodes):
                    slots.setdefault((pi, group.name, sc.name), []).append(len(tasks))
                    tasks.append((policy, sc.config, sc.seed + start,
                                  min(task_episodes, n - start), env_class, record))
    if progress is not None:
        progress(f"{len(tasks)} tasks of at most {task_episodes} landings on the "
                 f"{backend.name} backend")
    def report(done: int, total: int) -> None:  # about every tenth of the tasks
        if progress is not None and (done == total or 10 * done // total
                                     != 10 * (done - 1) // total):
            progress(f"{done}/{total} tasks done")

    runs = backend.map(_rollout_task, tasks, progress=report)
    for pi, policy in enumerate(policies):
        for group in groups:
            cases: list[Case] = []
            legs: list[str] = []
            for sc in group.scenarios:
                run = join_rollouts([runs[i] for i in slots[(pi, group.name, sc.name)]])
                n = len(run)
                config = policy.env_config(sc.config)
                records = suite.records(run.infos, config)
                cases.append(Case(sc.name, n, summarise(records), records))
                legs.extend(suite.leg_of(p) for p in run.params)
                if record_nominal and group.name == "nominal" and run.histories is not None:
                    ev.histories[policy.name] = {k: v[:, 0] for k, v in run.histories.items()}
                    params = run.params[0]
                    if isinstance(params, LanderParams):
                        ev.best_possible[sc.name] = params.best_possible_deceleration_m_s2
            group_records = {k: np.concatenate([c.records[k] for c in cases])
                             for k in EPISODE_FIELDS}
            leg = legs[0] if len(set(legs)) == 1 else "mixed"
            ev.results.append(Result(policy.name, policy.kind, group.name,
                                     sum(c.n_episodes for c in cases), summarise(group_records),
                                     cases, policy.description, leg))
    _add_oracle_gaps(ev)
    _add_normalised_scores(ev)
    ev.wall_time_s = time.perf_counter() - t0
    return ev


def _rollout_task(policy: Policy, config: AnyEnvConfig, seed: int, n: int, env_class: type,
                  record: bool) -> Rollout:
    """One task of :func:`evaluate`: ``n`` landings of ``policy`` from ``seed`` on."""
    return rollout(policy, config, seed=seed, n_episodes=n, env=env_class, record=record)


def _prepare_oracle(policy: OraclePolicy, cases: Sequence[tuple[AnyEnvConfig, int, int]],
                    env_class: type, backend: Backend,
                    progress: Callable[[str], None] | None) -> None:
    """Optimise (or load) the oracle's schedules of the landings ``(config, seed, n)`` on
    ``backend`` and keep them in the policy, which then replays them."""
    jobs = []
    for config, seed, n in cases:
        cfg = policy.env_config(config)
        if not isinstance(cfg, EnvConfig):
            raise ValueError(f"{policy.name} lands the first lander: config = {cfg!r} must be "
                             "an EnvConfig")
        jobs += [(p, cfg) for p in _landings(env_class, cfg, seed, n)]
    if progress is not None:
        progress(f"{policy.name}: {len(jobs)} landings")
    policy.remember(oracle_results(jobs, policy.settings, cache=policy.cache,
                                   backend=backend, progress=policy.progress,
                                   label=policy.name))


def _landings(env_class: type, config: AnyEnvConfig, seed: int, n: int) -> list[Any]:
    """The parameters of the landings ``seed, ..., seed + n - 1`` of a case (the draws of the
    benchmark's episodes)."""
    venv = env_class(n, config=config, parallel=False)
    venv.reset(seed=seed)
    params = list(venv.params)
    venv.close()
    return params


def oracle_results(
    jobs: Sequence[tuple[LanderParams, EnvConfig | None]],
    settings: OracleSettings | None = None,
    *,
    cache: bool | str | Path = True,
    backend: Backend | None = None,
    progress: bool = True,
    label: str = "oracle",
) -> list[OracleResult]:
    """The oracle's results of the landings ``(params, config)`` of ``jobs`` (as
    :func:`~vrd_gym.policies.oracle.oracle_schedules`, identical landings once): from the
    cache where there, else optimised on ``backend``, one task per landing, and stored in this
    process's cache. The results do not depend on the backend."""
    settings = settings or OracleSettings()
    if backend is None or isinstance(backend, LocalBackend):
        return oracle_schedules(jobs, settings, cache=cache, progress=progress, label=label)
    keys = [oracle_key(p, c, settings) for p, c in jobs]
    unique: dict[str, tuple[LanderParams, EnvConfig | None]] = {}
    for k, job in zip(keys, jobs, strict=True):
        unique.setdefault(k, job)
    folder = None if cache is False else (cache_dir() if cache is True else Path(cache))
    done: dict[str, OracleResult] = {}
    for k in unique:
        hit = load(folder / f"{k}.json", k) if folder is not None else None
        if hit is not None:
            done[k] = hit
    todo = [k for k in unique if k not in done]
    report = None
    if progress and todo:
        def report(n: int, total: int) -> None:
            print(f"{label}: {n}/{total} landings optimised ({backend.name} backend)",
                  file=sys.stderr)
    solved = backend.map(_optimise_task, [(*unique[k], settings) for k in todo],
                         progress=report)
    for k, result in zip(todo, solved, strict=True):
        if folder is not None:
            store(folder / f"{k}.json", result)
        done[k] = result
    return [done[k] for k in keys]


def _paired(a: Result, b: Result) -> tuple[np.ndarray, np.ndarray]:
    """The returns of two results on the episodes both ran, case by case (the first ones of a
    randomised case: the same seeds)."""
    xs, ys = [], []
    theirs = {c.case: c.records["return"] for c in b.cases}
    for c in a.cases:
        y = theirs.get(c.case)
        if y is None:
            continue
        k = min(len(c.records["return"]), len(y))
        xs.append(c.records["return"][:k])
        ys.append(y[:k])
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(ys)


def _reference_oracle(ev: Evaluation, scenario: str) -> Result | None:
    """The suite's reference oracle on the group, else the first oracle there, else None."""
    rows = ev.group_results(scenario)
    named = [r for r in rows if r.policy == ev.suite.reference_oracle]
    oracles = named or [r for r in rows if r.kind == "oracle"]
    return oracles[0] if oracles else None


def _add_oracle_gaps(ev: Evaluation) -> None:
    """``return_gap_to_oracle`` of every result and case: the mean over the episodes both the
    policy and the reference oracle ran, case by case (the first ones of a randomised case: the
    same seeds), of the policy's return minus the oracle's; NaN where the oracle did not run.
    A group's gap is the mean over all its paired episodes."""
    for r in ev.results:
        oracle = _reference_oracle(ev, r.scenario)
        if oracle is None:
            continue  # the gaps stay NaN
        ref = {c.case: c.returns for c in oracle.cases}
        for c in r.cases:
            c.metrics["return_gap_to_oracle"] = return_gap(c.returns, ref.get(c.case, []))
        mine, theirs = _paired(r, oracle)
        r.metrics["return_gap_to_oracle"] = float(np.mean(mine - theirs)) if mine.size \
            else math.nan


def _add_normalised_scores(ev: Evaluation) -> None:
    """Every result's normalised score on its group: 0 for the passive design of its leg, 1 for
    the oracle of its leg, over the episodes the policy, that design and that oracle all ran."""
    suite = ev.suite
    for r in ev.results:
        if r.leg == "mixed":
            r.normalised_note = "its episodes are of several legs"
            continue
        passive = ev.result(suite.passive_of(r.leg), r.scenario)
        oracle = ev.result(suite.oracle_of(r.leg), r.scenario)
        if passive is None or oracle is None:
            missing = [n for n, x in ((suite.passive_of(r.leg), passive),
                                      (suite.oracle_of(r.leg), oracle)) if x is None]
            r.normalised_note = f"needs {' and '.join(missing)} on this group"
            continue
        # the three on the same landings: the first ones of each case that all three ran
        k_cases = []
        for c in r.cases:
            theirs = [x for x in (passive, oracle) if any(d.case == c.case for d in x.cases)]
            if len(theirs) < 2:
                continue
            p_ret, o_ret = (x.case(c.case).records["return"] for x in theirs)
            k = min(c.n_episodes, p_ret.size, o_ret.size)
            k_cases.append((c.records["return"][:k], p_ret[:k], o_ret[:k]))
        if not k_cases:
            r.normalised_note = "no landing in common with the leg's passive design and oracle"
            continue
        rr, pp, oo = (np.concatenate(parts) for parts in zip(*k_cases, strict=True))
        score, lo, hi = normalised_score(rr, pp, oo)
        r.normalised_score, r.normalised_score_ci = score, (lo, hi)
        r.normalised_episodes = int(rr.size)


def _optimise_task(params: LanderParams, config: EnvConfig | None,
                   settings: OracleSettings) -> OracleResult:
    """One task of :func:`oracle_results`: one landing's optimisation (stored by the caller)."""
    return oracle_schedule(params, config, settings, cache=False)


def oracle_suite(
    groups: Iterable[ScenarioGroup] | None = None,
    *,
    suite: Suite | str = "vrd",
    episodes: int = DEFAULT_ORACLE_EPISODES,
    settings: OracleSettings | None = None,
    cache: bool | str | Path = True,
    progress: bool = True,
    oracle: OraclePolicy | None = None,
    backend: Backend | None = None,
) -> list[tuple[str, str, int, OracleResult]]:
    """The oracle of every landing of the suite (or of ``groups``): ``episodes`` landings of a
    randomised scenario (its first ones), one of a deterministic scenario. Returns ``(group,
    case, episode index, result)`` per landing. ``oracle`` chooses the leg (the VRD's by
    default); ``backend`` runs the optimisations (one task per landing; the results do not
    depend on it)."""
    if episodes < 1:
        raise ValueError(f"episodes = {episodes!r} must be at least 1")
    if isinstance(suite, str):
        suite = SUITES[suite]
    groups = list(suite.groups.values()) if groups is None else list(groups)
    oracle = oracle or OraclePolicy()
    env_class = vector_env_class(suite.env_id)
    labels: list[tuple[str, str, int]] = []
    jobs: list[tuple[LanderParams, Any]] = []
    for group in groups:
        for sc in group.scenarios:
            n = episodes if sc.randomised else 1
            config = oracle.env_config(sc.config)
            # the same draws as the benchmark's episodes
            for i, p in enumerate(_landings(env_class, config, sc.seed, n)):
                labels.append((group.name, sc.name, i))
                jobs.append((p, config))
    results = oracle_results(jobs, settings, cache=cache, backend=backend, progress=progress,
                             label=f"{oracle.name} suite")
    return [(*lab, r) for lab, r in zip(labels, results, strict=True)]

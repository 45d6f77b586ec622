"""The oracle's optimiser: CMA-ES over the schedules around the best bases of a landing.

A few CMA-ES instances (the ``cma`` package: each of the best bases with a scaling offset of a
small and of a large initial step and a shifting one) whose candidates of one generation are
simulated together, one :func:`~vrd_gym.policies.rollout` of the vector environment per
generation, every candidate on the same parameters (so a schedule's return is bitwise the
environment's). After ``prune_after`` generations only the best instances go on (the others sit
in worse basins: bottoming out, typically). Seeded; it stops when the best return has not
improved by ``tol`` for ``patience`` generations, at ``max_generations``, or when every
instance has stopped by its own criteria (among them a generation in which no candidate
changes the return at all: a foot held by friction, whose leg no damper can move). The result
reports the episodes simulated, the generations and the best return after each of them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from ...envs import EnvConfig, VRDLanderVectorEnv
from ...params import LanderParams
from ..episodes import Rollout, rollout
from .cache import OracleResult, cache_dir, landing_key, load, store
from .schedule import Schedule, base_schedules
from .settings import OracleSettings, oracle_env

__all__ = ["oracle_key", "oracle_schedule", "oracle_schedules"]


def oracle_key(params: LanderParams, config: EnvConfig | None = None,
               settings: OracleSettings | None = None) -> str:
    """The cache key of one landing: a hash of its parameters, the return-relevant settings of
    ``config`` (:func:`oracle_env`), the optimiser's settings and the code's version."""
    return landing_key(params, oracle_env(config), settings)


class _Population:
    """Candidate schedules on one landing: one reused vector environment per population size,
    each run a :func:`rollout` (episodes that end sit out the steps of the others)."""

    def __init__(self, params: LanderParams, env: Mapping[str, Any]):
        self.params = params
        self.config = EnvConfig(**env)
        self._envs: dict[int, VRDLanderVectorEnv] = {}

    def run(self, actions: np.ndarray) -> Rollout:
        n = actions.shape[0]
        venv = self._envs.get(n)
        if venv is None:
            venv = self._envs[n] = VRDLanderVectorEnv(
                n, config=self.config, autoreset_mode=AutoresetMode.DISABLED, parallel=False)
        return rollout(actions, params=self.params, vector_env=venv)


def _folder(cache: bool | str | Path) -> Path | None:
    return None if cache is False else (cache_dir() if cache is True else Path(cache))


def oracle_schedule(
    params: LanderParams,
    config: EnvConfig | None = None,
    settings: OracleSettings | None = None,
    *,
    cache: bool | str | Path = True,
    on_generation: Callable[[int, float], None] | None = None,
) -> OracleResult:
    """The optimised open-loop schedule of the landing ``params`` (loaded from the cache when
    there). ``config`` is the environment's configuration (its return-relevant settings
    count, :data:`~vrd_gym.policies.oracle.ORACLE_ENV_KEYS`; the defaults are the
    benchmark's). ``cache``: True (the default folder, :func:`cache_dir`), a folder, or False.
    ``on_generation(generation, best_return)`` is called after each generation."""
    settings = settings or OracleSettings()
    env = oracle_env(config)
    key = landing_key(params, env, settings)
    folder = _folder(cache)
    path = folder / f"{key}.json" if folder is not None else None
    if path is not None:
        hit = load(path, key)
        if hit is not None:
            return hit
    result = _optimise(params, env, settings, key, on_generation)
    if path is not None:
        store(path, result)
    return result


@dataclass
class _Run:
    """One CMA-ES instance: its schedule (base), the strategy, its best return so far."""

    sched: Schedule
    es: Any
    best: float


def _optimise(params: LanderParams, env: dict[str, Any], settings: OracleSettings, key: str,
              on_generation: Callable[[int, float], None] | None) -> OracleResult:
    # cma is an optional dependency (the oracle extra): imported when an optimisation runs
    import cma  # noqa: PLC0415

    t0 = time.perf_counter()
    cfg = EnvConfig(**env)
    bases = base_schedules(params, cfg, settings.plans)
    sim = _Population(params, env)
    best_base = bases[0]
    best_x: np.ndarray | None = None
    best_return = best_base.episode_return
    best_sched: Schedule | None = None
    history = [best_return]
    evaluations = len(bases)

    rng = np.random.default_rng(settings.seed)
    runs: list[_Run] = []
    for base in bases[: settings.n_start_bases]:
        for mode, sigma in settings.starts:
            sched = Schedule(base, params, env, settings, mode)
            es = cma.CMAEvolutionStrategy(np.zeros(sched.dim), sigma, {
                "popsize": settings.popsize, "seed": np.nan, "verbose": -9,
                # a generator of our own: cma would otherwise seed numpy's global one
                "randn": lambda *shape, _r=rng: _r.standard_normal(shape),
                "maxiter": settings.max_generations, "tolfun": settings.tol / 10,
            })
            runs.append(_Run(sched, es, base.episode_return))

    stale = 0
    generation = 0
    for generation in range(1, settings.max_generations + 1):
        if generation == settings.prune_after + 1 and len(runs) > settings.keep:
            # successive halving: the budget goes to the instances in the best basins
            runs = sorted(runs, key=lambda r: -r.best)[: settings.keep]
            stale = 0
        live = [r for r in runs if not r.es.stop()]
        if not live:
            generation -= 1
            break
        asked = [np.array(r.es.ask()) for r in live]
        acts = np.concatenate([r.sched.actions(x)
                               for r, x in zip(live, asked, strict=True)])
        res = sim.run(acts)
        evaluations += len(acts)
        before = best_return
        j = 0
        for run, x in zip(live, asked, strict=True):
            ret = res.returns[j: j + len(x)]
            j += len(x)
            run.es.tell(list(x), list(-ret))  # CMA-ES minimises
            i = int(np.argmax(ret))
            run.best = max(run.best, float(ret[i]))
            if ret[i] > best_return:
                best_return, best_x, best_sched = float(ret[i]), x[i].copy(), run.sched
        history.append(best_return)
        if on_generation is not None:
            on_generation(generation, best_return)
        stale = 0 if best_return > before + settings.tol else stale + 1
        if stale >= settings.patience and generation > settings.prune_after:
            break

    # the winner, replayed once more: its own episode's length and info
    if best_sched is None:
        actions, info, base_name = best_base.actions, best_base.info, best_base.name
    else:
        if best_x is None:  # set with best_sched
            raise RuntimeError("the best schedule has no parameters")
        full = best_sched.actions(best_x)
        final = sim.run(full)
        evaluations += 1
        n = max(int(final.lengths[0]), 1)
        actions, info = full[0, :n].copy(), final.infos[0]
        base_name = best_sched.name
        best_return = float(final.returns[0])
        if not best_return >= best_base.episode_return:  # a replay is exact; never worse
            actions, info, base_name = best_base.actions, best_base.info, best_base.name
            best_return = best_base.episode_return
    return OracleResult(
        key=key, params=params.to_dict(), env=dict(env), settings=asdict(settings),
        actions=np.ascontiguousarray(actions), episode_return=best_return, info=dict(info),
        base=base_name, base_returns={b.name: b.episode_return for b in bases},
        evaluations=evaluations, generations=generation, history=history,
        wall_time_s=time.perf_counter() - t0,
    )


def _progress(total: int, enabled: bool) -> Any:
    """A rich progress bar on stderr, or None (rich missing, disabled, nothing to do)."""
    if not enabled or total == 0:
        return None
    # rich is an optional dependency (the plot extra): without it there is no bar
    try:
        from rich.console import Console  # noqa: PLC0415
        from rich.progress import (  # noqa: PLC0415
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
    except ImportError:
        return None
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TimeRemainingColumn(),
                    console=Console(stderr=True), transient=False)


def oracle_schedules(
    jobs: Sequence[tuple[LanderParams, EnvConfig | None]],
    settings: OracleSettings | None = None,
    *,
    cache: bool | str | Path = True,
    progress: bool = True,
    label: str = "oracle",
    known: Mapping[str, OracleResult] | None = None,
) -> list[OracleResult]:
    """:func:`oracle_schedule` for each ``(params, config)`` of ``jobs`` (identical landings
    once), with a progress bar over the landings still to optimise. ``known``: results
    already at hand, by key (:func:`oracle_key`), looked up before the cache."""
    settings = settings or OracleSettings()
    envs = [oracle_env(c) for _, c in jobs]
    keys = [landing_key(p, e, settings) for (p, _), e in zip(jobs, envs, strict=True)]
    unique: dict[str, tuple[LanderParams, dict[str, Any]]] = {}
    for k, (p, _), e in zip(keys, jobs, envs, strict=True):
        unique.setdefault(k, (p, e))
    folder = _folder(cache)
    done: dict[str, OracleResult] = {}
    todo = []
    for k in unique:
        hit = known.get(k) if known is not None else None
        if hit is None and folder is not None:
            hit = load(folder / f"{k}.json", k)
        if hit is not None:
            done[k] = hit
        else:
            todo.append(k)
    bar = _progress(len(todo), progress)

    def solve(k: str, gen: Callable[[int, float], None] | None) -> OracleResult:
        p, e = unique[k]
        result = _optimise(p, e, settings, k, gen)
        if folder is not None:
            store(folder / f"{k}.json", result)
        return result

    if bar is None:
        for k in todo:
            done[k] = solve(k, None)
    else:
        with bar:
            task = bar.add_task(f"{label}: optimising", total=len(todo))
            for n, k in enumerate(todo):
                def gen(g: int, r: float, _n: int = n) -> None:
                    bar.update(task, description=f"{label}: landing {_n + 1}/{len(todo)}, "
                                                 f"generation {g}, best return {r:.4f}")
                done[k] = solve(k, gen)
                bar.advance(task)
    return [done[k] for k in keys]

"""The planar lander's oracle: the first oracle extended to the four channels of
``vrd_gym/VRDPlanarLander-v0`` (the damping and the ratchet of leg 1 and of legs 2-3).

The same method as the first oracle (:mod:`vrd_gym.policies.oracle`): it knows every parameter
of the episode, plans the whole landing open loop and maximises the environment's own return.

* **Bases**: every planar heuristic's realised actions on this very landing (one closed-loop
  episode each, its sensor noise seeded as the benchmark's episode is, so that the replay is the
  heuristic's landing exactly), and constant schedules (passive; ratchets engaged from the
  touchdown with the dampers open, half-open and closed).
* **Schedule** around a base (:class:`PlanarSchedule`): per damper an offset of its command in
  action units, piecewise linear through ``n_knots`` knots over the base's landing, and per
  ratchet a shift of the step from which it is engaged; a zero vector gives back the base.
* **Optimiser**: one CMA-ES instance (``cma``, seeded) from each of the ``n_start_bases`` best
  bases; each generation one rollout of the native vector environment on the landing's
  parameters; it stops when the best return has not improved by ``tol`` for ``patience``
  generations, at ``max_generations``, or when every instance has stopped. Every base is a
  candidate and the result is the best return seen, so the oracle is never worse than any
  heuristic on the same landing.
* **Cache**: one JSON file per landing in the first oracle's folder (:func:`cache_dir`), keyed
  by the parameters, the seed of the episode (its sensor noise, which the heuristics' bases
  see), the return-relevant settings of the environment, the optimiser's settings and the
  code's version; written atomically and validated when read (a bad file is recomputed).

:class:`PlanarOraclePolicy` (registered as ``planar-oracle``) replays each episode's schedule.
The benchmark prepares it (:meth:`PlanarOraclePolicy.prepare_landings`) with the landings and
seeds of its episodes, optimised on its backend, one task per landing.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from ... import PLANAR_ENV_ID
from ...atomic import atomic_write_text
from ...envs import AnyEnvConfig
from ...envs._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT
from ...envs.planar import PlanarEnvConfig
from ...envs.planar.vector import VRDPlanarLanderVectorEnv
from ...jsonsafe import json_safe
from ...params_planar import PlanarLanderParams
from ..base import Policy
from ..episodes import rollout, vector_env_class
from ..planar import PlanarHeuristic
from ..registry import make_policy, policy_names
from .cache import cache_dir, source_hash
from .schedule import ScheduleReplay, hat_weights, held_to

__all__ = [
    "PLANAR_ORACLE_ENV_KEYS",
    "PlanarOraclePolicy",
    "PlanarOracleResult",
    "PlanarOracleSettings",
    "PlanarSchedule",
    "planar_base_schedules",
    "planar_oracle_env",
    "planar_oracle_results",
    "planar_oracle_schedule",
]

#: Episodes of a randomised case the planar oracle runs by default (the first ones).
DEFAULT_PLANAR_ORACLE_EPISODES = 8

#: The settings of a PlanarEnvConfig that change the return of a given action sequence on given
#: parameters, and those that change the heuristics' bases (their sensors' noise, drawn after
#: the domain's draws).
PLANAR_ORACLE_ENV_KEYS: tuple[str, ...] = (
    "action_mode", "c_min", "c_max", "ctrl_dt", "sim_dt", "damper_time_constant",
    "ratchet_delay", "w_peak", "w_rebound", "w_bottom", "w_slide", "w_fail",
    "departure_height", "max_episode_steps", "sensor_noise", "domain",
)

#: The constant bases: (name, action).
CONSTANT_BASES: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
    ("constant-passive", (-1.0, -1.0, -1.0, -1.0)),
    ("constant-ratchets", (-1.0, 1.0, -1.0, 1.0)),
    ("constant-half-damping-ratchets", (0.0, 1.0, 0.0, 1.0)),
    ("constant-full-damping-ratchets", (1.0, 1.0, 1.0, 1.0)),
)

#: The modules whose source determines a result (the code's version in the key), relative to
#: the package.
_VERSION_MODULES: tuple[str, ...] = (
    "policies/oracle/planar.py", "policies/oracle/schedule.py", "policies/planar.py",
    "policies/heuristics.py", "policies/oracle/cache.py",
    "policies/base.py", "policies/episodes.py", "policies/registry.py", "params.py",
    "params_planar.py", "simulation.py", "simulation_planar.py", "envs/planar", "envs/_config.py",
    "envs/observation.py", "envs/domain.py", "envs/_vector_base.py", "physics",
)


@dataclass(frozen=True)
class PlanarOracleSettings:
    """The planar optimiser's settings (part of the cache key).

    Attributes:
        n_knots: knots of each damper's offset over the base's landing.
        knot_power: knot ``j`` of ``n`` at ``T (j / (n - 1)) ** knot_power`` (denser early).
        horizon_s: the knots span ``T = min(horizon_s, the base episode's length)`` [s].
        sigma: CMA-ES's initial step (action units; the ratchet shifts in knot spacings).
        popsize: candidates per instance and generation.
        n_start_bases: instances, one from each of the best bases.
        max_generations, patience, tol: see the module docstring (``tol`` in return units).
        seed: the optimiser's seed.
    """

    n_knots: int = 6
    knot_power: float = 1.5
    horizon_s: float = 0.4
    sigma: float = 0.5
    popsize: int = 10
    n_start_bases: int = 2
    max_generations: int = 12
    patience: int = 5
    tol: float = 1e-4
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_knots < 2:
            raise ValueError(f"n_knots = {self.n_knots!r} must be at least 2")
        for name in ("knot_power", "horizon_s", "sigma"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} = {getattr(self, name)!r} must be positive")
        if self.popsize < 2 or self.n_start_bases < 1 or self.max_generations < 0 or \
                self.patience < 1:
            raise ValueError("popsize must be at least 2, n_start_bases and patience at least "
                             "1, max_generations at least 0")


def planar_oracle_env(config: PlanarEnvConfig | None = None) -> dict[str, Any]:
    """The return-relevant settings of ``config`` (:data:`PLANAR_ORACLE_ENV_KEYS`) as plain
    data; a configuration the oracle cannot plan for raises ValueError."""
    cfg = config if config is not None else PlanarEnvConfig()
    if not isinstance(cfg, PlanarEnvConfig):
        raise ValueError(f"config must be a PlanarEnvConfig or None; got {config!r}")
    if cfg.action_mode != "damping+ratchet":
        raise ValueError("the planar oracle commands the dampers and the ratchets: action_mode "
                         f"must be 'damping+ratchet'; got {cfg.action_mode!r}")
    if cfg.max_episode_steps is None:
        raise ValueError("the planar oracle needs a finite max_episode_steps (its schedule's "
                         "length)")
    noise = cfg.sensor_noise
    return {
        "action_mode": cfg.action_mode, "c_min": cfg.c_min, "c_max": cfg.c_max,
        "ctrl_dt": cfg.ctrl_dt, "sim_dt": cfg.sim_dt,
        "damper_time_constant": cfg.damper_time_constant, "ratchet_delay": cfg.ratchet_delay,
        **cfg.weights, "departure_height": cfg.departure_height,
        "max_episode_steps": cfg.max_episode_steps,
        "sensor_noise": [0.0] if noise is None else [float(x) for x in noise],
        # the domain's draws come before the sensor noise's from one generator: a heuristic's
        # base sees the benchmark episode's noise only in the same domain
        "domain": cfg.arguments["domain"],
    }


def _config(env: Mapping[str, Any]) -> PlanarEnvConfig:
    kw = {k: v for k, v in env.items() if k != "sensor_noise"}
    noise = env["sensor_noise"]
    return PlanarEnvConfig(**kw, sensor_noise=noise[0] if len(noise) == 1 else noise)


_CODE_VERSION: str | None = None


def code_version() -> str:
    """A hash of the source of every module that determines a planar oracle result, and of the
    versions of cma, numpy and numba."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        _CODE_VERSION = source_hash(_VERSION_MODULES)
    return _CODE_VERSION


def landing_key(params: PlanarLanderParams, env: Mapping[str, Any], seed: int,
                settings: PlanarOracleSettings) -> str:
    """The cache key of one landing (see the module docstring)."""
    blob = json.dumps({"params": params.to_dict(), "env": dict(env), "seed": int(seed),
                       "settings": asdict(settings), "code": code_version()},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


@dataclass
class PlanarOracleResult:
    """The optimised schedule of one planar landing and how it was found."""

    key: str
    seed: int
    actions: np.ndarray  # (steps of the episode, 4)
    episode_return: float
    info: dict[str, Any]
    base: str
    base_returns: dict[str, float]
    evaluations: int
    generations: int
    wall_time_s: float
    from_cache: bool = False

    @property
    def best_heuristic(self) -> tuple[str, float]:
        """The best heuristic on this landing and its return."""
        names = [n for n in self.base_returns
                 if n in policy_names("heuristics", env_id=PLANAR_ENV_ID)]
        if not names:
            return "", math.nan
        name = max(names, key=self.base_returns.__getitem__)
        return name, self.base_returns[name]

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["actions"] = self.actions.tolist()
        d.pop("from_cache")
        return json_safe(d)


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def load(path: Path, key: str) -> PlanarOracleResult | None:
    """The cached result at ``path`` if it is a valid result of the landing ``key``: the
    fields, the key, an action schedule of finite quadruples in [-1, 1] as long as its episode,
    a finite return equal to its info's; else None (the landing is optimised again)."""
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None
    fields = {"key", "seed", "actions", "episode_return", "info", "base", "base_returns",
              "evaluations", "generations", "wall_time_s"}
    if not isinstance(d, dict) or set(d) != fields or d["key"] != key:
        return None
    acts, info = d["actions"], d["info"]
    if not (isinstance(acts, list) and acts and isinstance(info, dict)):
        return None
    if not all(isinstance(a, list) and len(a) == 4 and all(_finite(x) and abs(x) <= 1.0
                                                            for x in a) for a in acts):
        return None
    if not (_finite(d["episode_return"]) and info.get("episode_return") == d["episode_return"]
            and _finite(info.get("duration"))):
        return None
    try:
        return PlanarOracleResult(
            key=key, seed=int(d["seed"]), actions=np.asarray(acts, dtype=np.float64),
            episode_return=float(d["episode_return"]),
            info={k: (math.inf if v is None else v) for k, v in info.items()},
            base=str(d["base"]), base_returns=dict(d["base_returns"]),
            evaluations=int(d["evaluations"]), generations=int(d["generations"]),
            wall_time_s=float(d["wall_time_s"]), from_cache=True)
    except (TypeError, ValueError):
        return None


# --------------------------------------------------------------------- the bases --
@dataclass
class PlanarBase:
    """A schedule the optimisation may start from: realised actions and their outcome."""

    name: str
    actions: np.ndarray  # (steps, 4)
    episode_return: float
    info: dict[str, Any]


def _realised(a: np.ndarray) -> np.ndarray:
    """Actions as the environment realises them: the dampers' commands clipped, the ratchets
    engaged (1) or not (-1), so that a replay is the same landing."""
    out = np.clip(a, -1.0, 1.0)
    out[:, 1] = np.where(a[:, 1] > 0.0, 1.0, -1.0)
    out[:, 3] = np.where(a[:, 3] > 0.0, 1.0, -1.0)
    return out


def planar_base_schedules(params: PlanarLanderParams, config: PlanarEnvConfig | None = None,
                          seed: int = 0) -> list[PlanarBase]:
    """Every planar heuristic's realised schedule on ``params`` (its episode seeded ``seed``:
    the benchmark's sensor noise) and the constant bases, each with its outcome; best first."""
    env = planar_oracle_env(config)
    cfg = _config(env)
    out: list[PlanarBase] = []
    for name in policy_names("heuristics", env_id=PLANAR_ENV_ID):
        h = make_policy(name)
        if isinstance(h, PlanarHeuristic):  # the controller's command range is the environment's
            h.c_min, h.c_max, h.ctrl_dt = env["c_min"], env["c_max"], env["ctrl_dt"]
        hcfg = h.env_config(cfg)
        if planar_oracle_env(hcfg) != env or \
                h.env_overrides.get("spring", params.leg.spring_model) != params.leg.spring_model:
            continue  # a controller of another leg or another setting: not one of this leg's
        run = rollout(h, hcfg, params=params, seed=seed, record_actions=True, parallel=False,
                      env=PLANAR_ENV_ID)
        if run.actions is None:
            raise RuntimeError(f"the rollout of {name!r} recorded no actions")
        a = _realised(run.actions[0, : int(run.lengths[0])])
        out.append(PlanarBase(name, a, float(run.returns[0]), run.infos[0]))
    acts = np.stack([np.tile(a, (env["max_episode_steps"], 1)) for _, a in CONSTANT_BASES])
    run = rollout(acts, cfg, params=params, seed=seed, parallel=False, env=PLANAR_ENV_ID)
    for (name, _), a, n, info in zip(CONSTANT_BASES, acts, run.lengths, run.infos, strict=True):
        out.append(PlanarBase(name, a[: max(int(n), 1)].copy(), float(info["episode_return"]),
                              info))
    out.sort(key=lambda b: -b.episode_return)
    return out


class PlanarSchedule:
    """The parametrised four-channel schedule around a base.

    ``x`` has ``2 n_knots + 2`` components: the offsets of leg 1's damping command at the knots,
    those of legs 2-3's (action units, added to the base's command and clipped to [-1, 1]),
    then the shifts of leg 1's and of legs 2-3's ratchet engagement, in knot spacings (from the
    base's first engaged step; a base that never engages counts from the end of its landing).
    From its first engaged step a ratchet stays engaged. A zero ``x`` gives back the base
    (whose ratchets, the heuristics' latches and the constants, engage once and stay).
    """

    def __init__(self, base: PlanarBase, env: Mapping[str, Any],
                 settings: PlanarOracleSettings):
        steps = int(env["max_episode_steps"])
        self.base = held_to(base.actions, steps)
        self.name = base.name
        self.steps = steps
        dt = float(env["ctrl_dt"])
        horizon = min(settings.horizon_s, max(len(base.actions), 2) * dt)
        n = settings.n_knots
        self.n_knots = n
        knots = horizon * np.linspace(0.0, 1.0, n) ** settings.knot_power
        self.weights = hat_weights(np.arange(steps) * dt, knots)
        self.unit = horizon / (n - 1) / dt  # steps per unit of a ratchet's shift
        self.first_on = []
        for col in (1, 3):
            on = np.flatnonzero(self.base[:, col] > 0.0)
            self.first_on.append(int(on[0]) if on.size else min(len(base.actions), steps))
        self.dim = 2 * n + 2

    def actions(self, x: np.ndarray) -> np.ndarray:
        """The action sequences ``(m, steps, 4)`` of the parameter vectors ``x`` ``(m, dim)``."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        n = self.n_knots
        out = np.empty((x.shape[0], self.steps, 4))
        out[:, :, 0] = np.clip(self.base[:, 0] + x[:, :n] @ self.weights.T, -1.0, 1.0)
        out[:, :, 2] = np.clip(self.base[:, 2] + x[:, n: 2 * n] @ self.weights.T, -1.0, 1.0)
        k = np.arange(self.steps)[None, :]
        for j, col in enumerate((1, 3)):
            k_on = np.clip(np.rint(self.first_on[j] + x[:, 2 * n + j] * self.unit), 0,
                           self.steps)
            out[:, :, col] = np.where(k >= k_on[:, None], 1.0, -1.0)
        return out


def _optimise(params: PlanarLanderParams, env: dict[str, Any], seed: int,
              settings: PlanarOracleSettings, key: str) -> PlanarOracleResult:
    # cma is an optional dependency (the oracle extra): imported when an optimisation runs
    import cma  # noqa: PLC0415

    t0 = time.perf_counter()
    cfg = _config(env)
    bases = planar_base_schedules(params, cfg, seed)
    best = bases[0]
    best_actions, best_return, best_info, best_name = best.actions, best.episode_return, \
        best.info, best.name
    evaluations = len(bases)
    rng = np.random.default_rng(settings.seed)
    runs = []
    for base in bases[: settings.n_start_bases]:
        sched = PlanarSchedule(base, env, settings)
        es = cma.CMAEvolutionStrategy(np.zeros(sched.dim), settings.sigma, {
            "popsize": settings.popsize, "seed": np.nan, "verbose": -9,
            # a generator of our own: cma would otherwise seed numpy's global one
            "randn": lambda *shape, _r=rng: _r.standard_normal(shape),
            "maxiter": max(settings.max_generations, 1), "tolfun": settings.tol / 10})
        runs.append((sched, es))
    venvs: dict[int, VRDPlanarLanderVectorEnv] = {}
    stale = generation = 0
    for generation in range(1, settings.max_generations + 1):
        live = [(s, es) for s, es in runs if not es.stop()]
        if not live:
            generation -= 1
            break
        asked = [np.array(es.ask()) for _, es in live]
        acts = np.concatenate([s.actions(x) for (s, _), x in zip(live, asked, strict=True)])
        m = acts.shape[0]
        if m not in venvs:
            venvs[m] = VRDPlanarLanderVectorEnv(m, config=cfg,
                                                autoreset_mode=AutoresetMode.DISABLED,
                                                parallel=False)
        res = rollout(acts, params=params, seed=seed, vector_env=venvs[m])
        evaluations += m
        before = best_return
        j = 0
        for (sched, es), x in zip(live, asked, strict=True):
            ret = res.returns[j: j + len(x)]
            es.tell(list(x), list(-ret))  # CMA-ES minimises
            i = int(np.argmax(ret))
            if ret[i] > best_return:
                n_i = max(int(res.lengths[j + i]), 1)
                best_actions = acts[j + i, :n_i].copy()
                best_return, best_info = float(ret[i]), res.infos[j + i]
                best_name = sched.name
            j += len(x)
        stale = 0 if best_return > before + settings.tol else stale + 1
        if stale >= settings.patience:
            break
    for v in venvs.values():
        v.close()
    return PlanarOracleResult(
        key=key, seed=int(seed), actions=np.ascontiguousarray(best_actions),
        episode_return=best_return, info=dict(best_info), base=best_name,
        base_returns={b.name: b.episode_return for b in bases}, evaluations=evaluations,
        generations=generation, wall_time_s=time.perf_counter() - t0)


def _folder(cache: bool | str | Path) -> Path | None:
    return None if cache is False else (cache_dir() if cache is True else Path(cache))


def planar_oracle_schedule(params: PlanarLanderParams, config: PlanarEnvConfig | None = None,
                           seed: int = 0, settings: PlanarOracleSettings | None = None, *,
                           cache: bool | str | Path = True) -> PlanarOracleResult:
    """The optimised schedule of the landing ``params`` whose episode is seeded ``seed`` (from
    the cache when there)."""
    return planar_oracle_results([(params, config, seed)], settings, cache=cache,
                                 progress=False)[0]


def optimise_task(params: PlanarLanderParams, env: dict[str, Any], seed: int,
                  settings: PlanarOracleSettings, key: str) -> PlanarOracleResult:
    """One landing's optimisation (a backend's task: a module-level function)."""
    return _optimise(params, env, seed, settings, key)


def planar_oracle_results(
    jobs: Sequence[tuple[PlanarLanderParams, PlanarEnvConfig | None, int]],
    settings: PlanarOracleSettings | None = None, *, cache: bool | str | Path = True,
    backend: Any = None, progress: bool = True, label: str = "planar-oracle",
) -> list[PlanarOracleResult]:
    """The results of the landings ``(params, config, seed)`` (identical ones once): from the
    cache where there, else optimised, one task per landing on ``backend`` (an object with
    ``map(fn, tasks)``, :class:`vrd_gym.benchmark.backend.LocalBackend` for instance; None: in
    this process), and stored. The results do not depend on the backend."""
    settings = settings or PlanarOracleSettings()
    envs = [planar_oracle_env(c) for _, c, _ in jobs]
    keys = [landing_key(p, e, s, settings) for (p, _, s), e in zip(jobs, envs, strict=True)]
    unique: dict[str, tuple[PlanarLanderParams, dict[str, Any], int]] = {}
    for k, (p, _, s), e in zip(keys, jobs, envs, strict=True):
        unique.setdefault(k, (p, e, int(s)))
    folder = _folder(cache)
    done: dict[str, PlanarOracleResult] = {}
    for k in unique:
        hit = load(folder / f"{k}.json", k) if folder is not None else None
        if hit is not None:
            done[k] = hit
    todo = [k for k in unique if k not in done]
    tasks = [(*unique[k], settings, k) for k in todo]

    def report(n: int, total: int) -> None:
        if progress:
            print(f"{label}: {n}/{total} landings optimised", file=sys.stderr)

    if backend is None:
        solved = []
        for i, t in enumerate(tasks):
            solved.append(optimise_task(*t))
            report(i + 1, len(tasks))
    else:
        solved = backend.map(optimise_task, tasks, progress=report)
    for k, r in zip(todo, solved, strict=True):
        if folder is not None:
            atomic_write_text(folder / f"{k}.json", json.dumps(r.to_json(), allow_nan=False))
        done[k] = r
    return [done[k] for k in keys]


# -------------------------------------------------------------------- the policy --
class PlanarOraclePolicy(ScheduleReplay, Policy):
    """The planar oracle as a policy: replays each episode's optimised four-channel schedule.

    The benchmark calls :meth:`prepare_landings` with its cases (it knows each episode's seed,
    hence the sensor noise the heuristics' bases see); a rollout then calls ``plan(params,
    config)``, which takes each landing's schedule from those, else optimises it with the
    episode seeded ``fallback_seed`` (a rollout does not tell a policy its seeds).

    Args:
        settings: the optimiser's settings.
        cache: True (the default folder), a folder, or False.
        progress: report the optimisations on stderr.
        max_episodes: the episodes of a randomised case it runs (the first ones).
        c_min, c_max, ctrl_dt: the actuators' range [N m s/rad] and control interval [s].
        fallback_seed: see above.
    """

    name = "planar-oracle"
    _replay_name = "the planar oracle"
    kind = "oracle"
    description = ("trajectory optimisation (CMA-ES) of open-loop per-leg damping and ratchet "
                   "schedules, knowing every parameter of the episode")
    needs_episode_parameters = True

    def __init__(self, settings: PlanarOracleSettings | None = None, *,
                 cache: bool | str | Path = True, progress: bool = True,
                 max_episodes: int | None = DEFAULT_PLANAR_ORACLE_EPISODES,
                 c_min: float = DEFAULT_C_MIN, c_max: float = DEFAULT_C_MAX,
                 ctrl_dt: float = DEFAULT_CTRL_DT, fallback_seed: int = 0):
        if max_episodes is not None and max_episodes < 1:
            raise ValueError(f"max_episodes = {max_episodes!r} must be at least 1 or None")
        self.settings = settings or PlanarOracleSettings()
        self.cache = cache
        self.progress = progress
        self.max_episodes = max_episodes
        self.fallback_seed = int(fallback_seed)
        self._env: dict[str, Any] = {"spring": "vrd", "action_mode": "damping+ratchet",
                                     "c_min": float(c_min), "c_max": float(c_max),
                                     "ctrl_dt": float(ctrl_dt)}
        planar_oracle_env(PlanarEnvConfig(**self._env))  # a bad range fails here
        self._known: dict[str, PlanarOracleResult] = {}
        self.results: list[PlanarOracleResult] = []
        self._schedules: list[np.ndarray] = []
        self._k = 0

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        return MappingProxyType(dict(self._env))

    @staticmethod
    def _memo(params: PlanarLanderParams, env: Mapping[str, Any]) -> str:
        return json.dumps({"params": params.to_dict(), "env": dict(env)}, sort_keys=True,
                          default=str)

    def prepare_landings(self, cases: Sequence[tuple[Any, int, int]], env_class: type | None,
                         backend: Any = None, progress: Callable[[str], None] | None = None
                         ) -> None:
        """Optimise (or load) the schedules of the landings ``(config, seed, n)`` (episodes
        ``seed, ..., seed + n - 1`` of a case) on ``backend`` and keep them for :meth:`plan`."""
        cls = env_class or vector_env_class(PLANAR_ENV_ID)
        jobs = []
        for config, seed, n in cases:
            cfg = self.env_config(config)
            venv = cls(n, config=cfg, parallel=False)
            venv.reset(seed=seed)  # the draws of the benchmark's episodes
            jobs += [(p, cfg, seed + i) for i, p in enumerate(venv.params)]
            venv.close()
        if progress is not None:
            progress(f"{self.name}: {len(jobs)} landings")
        results = planar_oracle_results(jobs, self.settings, cache=self.cache, backend=backend,
                                        progress=self.progress, label=self.name)
        for (p, cfg, _), r in zip(jobs, results, strict=True):
            self._known[self._memo(p, planar_oracle_env(cfg))] = r

    def plan(self, params: Sequence[PlanarLanderParams], config: AnyEnvConfig) -> None:
        if not isinstance(config, PlanarEnvConfig):
            raise ValueError(f"{self.name} lands the planar lander: config = {config!r} must be "
                             "a PlanarEnvConfig")
        config = self.env_config(config)
        env = planar_oracle_env(config)
        missing = [p for p in params if self._memo(p, env) not in self._known]
        if missing:
            got = planar_oracle_results([(p, config, self.fallback_seed) for p in missing],
                                        self.settings, cache=self.cache,
                                        progress=self.progress, label=self.name)
            for p, r in zip(missing, got, strict=True):
                self._known[self._memo(p, env)] = r
        self.results = [self._known[self._memo(p, env)] for p in params]
        self._schedules = [r.actions for r in self.results]
        self._k = 0

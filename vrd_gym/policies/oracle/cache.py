"""The oracle's results and their cache on disk.

One JSON file per landing, keyed by a hash of the parameters, the environment configuration
(its return-relevant part), the optimiser's settings and the code's version (the source of
every module that determines the result), in ``$VRD_GYM_CACHE/oracle``, or ``.cache/oracle`` at
the repository root. A file is written atomically (a temporary file renamed into place) and
validated when read (:func:`load`): its shape, its key (recomputed from the parameters, the
environment and the settings it holds), a finite action schedule in the action space as long
as the episode it records, a finite return equal to its info's; a file that fails any of these
is not used, and the landing is optimised again (and the file rewritten).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

from ...atomic import atomic_write_text
from ...jsonsafe import json_safe
from ...params import LanderParams
from ..registry import policy_names
from .settings import OracleSettings

__all__ = ["OracleResult", "cache_dir", "code_version", "landing_key", "load", "store",
           "validate"]

#: The package's folder (``vrd_gym``).
_PACKAGE = Path(__file__).resolve().parents[2]

#: The modules whose source determines an oracle result (the code's version of the cache key),
#: relative to the package.
_VERSION_MODULES: tuple[str, ...] = (
    "policies/oracle", "policies/base.py", "policies/episodes.py", "policies/heuristics.py",
    "policies/passive.py", "policies/registry.py", "params.py", "simulation.py",
    "envs/_step.py", "envs/_config.py", "envs/observation.py", "envs/vector.py",
    "envs/_vector_base.py", "envs/domain.py", "physics",
)


@dataclass
class OracleResult:
    """The optimised schedule of one landing and how it was found."""

    key: str
    params: dict[str, Any]
    env: dict[str, Any]
    settings: dict[str, Any]
    actions: np.ndarray  # (steps of the episode, 2): the schedule replayed
    episode_return: float
    info: dict[str, Any]  # the last step's info of the optimised landing
    base: str  # the base the best schedule was built on
    base_returns: dict[str, float]  # every base's return (the heuristics' and the plans')
    evaluations: int  # episodes simulated (bases included)
    generations: int
    history: list[float]  # best return after the bases (entry 0) and after each generation
    wall_time_s: float
    from_cache: bool = False

    @property
    def best_heuristic(self) -> tuple[str, float]:
        """The best heuristic controller on this landing and its return."""
        heuristics = set(policy_names("heuristics"))
        names = [n for n in self.base_returns if n in heuristics]
        if not names:
            return "", math.nan
        name = max(names, key=self.base_returns.__getitem__)
        return name, self.base_returns[name]

    def converged_generation(self, tol: float = 1e-3) -> int:
        """The first generation after which the best return was within ``tol`` of the final."""
        h = self.history
        return next(i for i, r in enumerate(h) if r >= h[-1] - tol)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["actions"] = self.actions.tolist()
        d.pop("from_cache")
        return json_safe(d)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> OracleResult:
        d = dict(d)
        d["actions"] = np.asarray(d["actions"], dtype=np.float64).reshape(-1, 2)
        # JSON has no infinity: the environment's info sentinel (inf: never happened) is null
        d["info"] = {k: (math.inf if v is None else v) for k, v in d["info"].items()}
        return cls(**d, from_cache=True)


def cache_dir() -> Path:
    """``$VRD_GYM_CACHE/oracle``, else ``.cache/oracle`` at the repository root (the folder
    holding ``pyproject.toml`` above the package), else in the working directory."""
    env = os.environ.get("VRD_GYM_CACHE")
    if env:
        return Path(env) / "oracle"
    root = _PACKAGE.parent
    if (root / "pyproject.toml").is_file():
        return root / ".cache" / "oracle"
    return Path.cwd() / ".cache" / "oracle"


_CODE_VERSION: str | None = None


def code_version() -> str:
    """A hash of the source of every module that determines an oracle result (the physics,
    the environment's step, the heuristics, the oracle) and of the versions of the optimiser,
    numpy and numba."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        _CODE_VERSION = source_hash(_VERSION_MODULES)
    return _CODE_VERSION


def source_hash(modules: tuple[str, ...]) -> str:
    """A hash of the source of ``modules`` (paths below the package: a module, or a folder for
    every module in it) and of the versions of cma, numpy and numba (16 hex digits)."""
    h = hashlib.sha256()
    for rel in modules:
        path = _PACKAGE / rel
        files = sorted(path.glob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(f.relative_to(_PACKAGE).as_posix().encode())
            h.update(f.read_bytes())
    # cma is an optional dependency (the oracle extra): imported when a key is made
    import cma  # noqa: PLC0415

    h.update(f"cma {cma.__version__} numpy {np.__version__} numba {numba.__version__}"
             .encode())
    return h.hexdigest()[:16]


def landing_key(params: LanderParams, env: Mapping[str, Any],
                settings: OracleSettings | None = None) -> str:
    """The cache key of one landing: a hash of its parameters, the oracle's environment
    settings (:func:`~vrd_gym.policies.oracle.oracle_env`), the settings and
    :func:`code_version`."""
    return _key(params.to_dict(), dict(env), asdict(settings or OracleSettings()))


def _key(params: Mapping[str, Any], env: Mapping[str, Any], settings: Mapping[str, Any]) -> str:
    blob = json.dumps({"params": dict(params), "env": dict(env), "settings": dict(settings),
                       "code": code_version()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


#: The fields of a cache file and the JSON types each must have.
_FIELDS: dict[str, tuple[type, ...]] = {
    "key": (str,), "params": (dict,), "env": (dict,), "settings": (dict,), "actions": (list,),
    "episode_return": (int, float), "info": (dict,), "base": (str,), "base_returns": (dict,),
    "evaluations": (int,), "generations": (int,), "history": (list,),
    "wall_time_s": (int, float),
}


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate(d: Any, key: str) -> str | None:
    """Why the decoded cache file ``d`` is not a valid result of the landing ``key`` (None if
    it is): the shape and types of its fields, its key (recomputed from what it holds), an
    action schedule of finite pairs in [-1, 1] as long as the episode it records
    (``info["duration"] / env["ctrl_dt"]`` steps), finite returns."""
    if not isinstance(d, dict):
        return f"not a JSON object ({type(d).__name__})"
    if set(d) != set(_FIELDS):
        return f"fields {sorted(d)}, not {sorted(_FIELDS)}"
    for name, types in _FIELDS.items():
        if not isinstance(d[name], types) or isinstance(d[name], bool):
            return f"{name} is a {type(d[name]).__name__}"
    if d["key"] != key:
        return f"the key {d['key']!r} is another landing's"
    try:
        if _key(d["params"], d["env"], d["settings"]) != key:
            return "its parameters, environment or settings are not those of its key"
    except (TypeError, ValueError):
        return "its parameters, environment or settings are not JSON data"
    acts = d["actions"]
    if not acts or not all(isinstance(a, list) and len(a) == 2 and all(
            _number(x) and abs(x) <= 1.0 + 1e-12 for x in a) for a in acts):
        return "its actions are not pairs of finite numbers in [-1, 1]"
    info, env = d["info"], d["env"]
    dt, duration = env.get("ctrl_dt"), info.get("duration")
    if not (_number(dt) and dt > 0.0 and _number(duration)):
        return "its env has no ctrl_dt or its info no duration"
    steps = round(duration / dt)
    if len(acts) != steps:
        return f"{len(acts)} actions for an episode of {steps} steps"
    if not (_number(d["episode_return"]) and info.get("episode_return") == d["episode_return"]):
        return "its return is not finite or not its info's"
    if not (d["history"] and all(_number(x) for x in d["history"])):
        return "its history is not finite numbers"
    if not all(isinstance(k, str) and (v is None or _number(v))
               for k, v in d["base_returns"].items()):
        return "its base returns are not numbers"
    return None


def load(path: Path, key: str) -> OracleResult | None:
    """The cached result at ``path`` if it is a valid result of the landing ``key``
    (:func:`validate`); None if it is missing, unreadable, another landing's, or not valid
    (the caller then optimises again and overwrites it)."""
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None
    if validate(d, key) is not None:
        return None
    try:
        return OracleResult.from_json(d)
    except (TypeError, ValueError, KeyError):
        return None


def store(path: Path, result: OracleResult) -> None:
    """Write ``result`` to ``path`` atomically (a concurrent reader never sees half a file)."""
    atomic_write_text(path, json.dumps(result.to_json(), allow_nan=False))

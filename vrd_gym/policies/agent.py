"""Trained stable-baselines3 agents as policies: :func:`load_agent`, :class:`AgentPolicy`.

A trained agent is a folder holding ``model.zip`` (the stable-baselines3 model), with
``vecnormalize.pkl`` (the ``VecNormalize`` statistics of the observations it was trained behind)
and ``run.json`` (written by ``python -m agents.train``: the algorithm, the environment
arguments, the frame skip and frame stack) beside it. stable-baselines3 and torch are optional
dependencies (the ``train`` extra): they are imported by :func:`load_agent` only, so that the
rest of the package runs without them.
"""

from __future__ import annotations

import io
import json
import pickle
import zipfile
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import ENV_ID as _LANDER_ENV_ID
from .base import Policy
from .residual import ResidualPolicy, make_base

__all__ = [
    "AGENT_ENV_KEYS",
    "DEFAULT_AGENTS_DIR",
    "AgentPolicy",
    "load_agent",
    "shipped_agents",
]

#: Where ``all`` looks for shipped agents (a folder per agent holding ``model.zip``), relative
#: to the working directory: the repository's ``agents/pretrained``.
DEFAULT_AGENTS_DIR = Path("agents") / "pretrained"

#: Environment arguments of a trained agent's run that define what it observes and commands;
#: the evaluation gives them to the agent's environment (the scenario sets the rest).
AGENT_ENV_KEYS = ("action_mode", "observe_params", "c_min", "c_max", "ctrl_dt", "sim_dt",
                  "spring", "damped")


class AgentPolicy(Policy):
    """A trained stable-baselines3 model as a :class:`Policy` (deterministic actions).

    ``normalizer`` is the ``VecNormalize`` the model was trained behind (its observation
    statistics are applied, never updated), or None. ``env_overrides`` are the environment
    arguments the model needs to see the observations it was trained on (e.g.
    ``observe_params``). ``action_repeat`` k: the model decides at the first step of an
    episode and every k steps after, and its action is held in between (a model trained with
    rl-zoo3's ``FrameSkip``). ``frame_stack`` n: the model sees its last n (normalised)
    observations side by side, zeros before the episode's first, as stable-baselines3's
    ``VecFrameStack`` gives them (rl-zoo3's ``frame_stack``).
    """

    kind = "agent"

    def __init__(self, model: Any, normalizer: Any = None, *, name: str = "agent",
                 env_overrides: Mapping[str, Any] | None = None, description: str = "",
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
        self._env_overrides = dict(env_overrides or {})

    @property
    def env_overrides(self) -> Mapping[str, Any]:
        return MappingProxyType(dict(self._env_overrides))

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

    def __getstate__(self) -> dict[str, Any]:
        """The policy as data another process can load (a Ray task's worker): the model as
        stable-baselines3 saves it, the normaliser as its pickle (bit for bit the same
        actions)."""
        state = dict(self.__dict__)
        buf = io.BytesIO()
        self.model.save(buf)
        state["model"] = (type(self.model), buf.getvalue())
        if self.normalizer is not None:
            # a VecNormalize that was loaded from its file lacks what its own pickling
            # removes: pickle a copy that has them
            norm = object.__new__(type(self.normalizer))
            norm.__dict__.update({"venv": None, "class_attributes": {}, "returns": None,
                                  **self.normalizer.__dict__})
            state["normalizer"] = pickle.dumps(norm)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        # torch and stable-baselines3 (the train extra) are needed to load an agent
        import torch  # noqa: PLC0415

        torch.set_num_threads(1)  # inference on small batches: threads only add overhead
        cls, blob = state["model"]
        state = {**state, "model": cls.load(io.BytesIO(blob), device="cpu")}
        if state.get("normalizer") is not None:
            state["normalizer"] = pickle.loads(state["normalizer"])  # noqa: S301 - our own
        self.__dict__.update(state)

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


def _run_info(model_path: Path) -> dict[str, Any]:
    """``run.json`` beside the model as a dict ({} without one); ValueError naming the file if
    it is not a JSON object."""
    run = model_path.parent / "run.json"
    if not run.is_file():
        return {}
    try:
        info = json.loads(run.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{run}: not a readable run.json ({exc})") from None
    if not isinstance(info, dict):
        raise ValueError(f"{run}: not a run.json (a JSON object); got {type(info).__name__}")
    return info


def _model_data(model_path: Path) -> dict[str, Any]:
    """The ``data`` entry of a stable-baselines3 model file; ValueError naming the file if it
    is not one (empty, truncated, not a zip, no data)."""
    try:
        with zipfile.ZipFile(model_path) as zf:
            data = json.loads(zf.read("data"))
    except (OSError, zipfile.BadZipFile, KeyError, ValueError, EOFError) as exc:
        raise ValueError(f"{model_path}: not a readable stable-baselines3 model file "
                         f"({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{model_path}: not a stable-baselines3 model file (its data is not "
                         "a JSON object)")
    return data


def _algo_of(model_path: Path, run: Mapping[str, Any]) -> str:
    """The algorithm's name in lower case (``ppo``, ``recurrentppo``, ``tqc``), from ``run.json``
    beside the model or the model file's metadata."""
    algo = run.get("algo")
    if algo:
        return str(algo).lower()
    data = _model_data(model_path)
    policy_class = data.get("policy_class")
    module = str(policy_class.get("__module__", "")) if isinstance(policy_class, dict) else ""
    for folder, algo in (("ppo_recurrent", "recurrentppo"), ("ppo", "ppo"), ("sac", "sac"),
                         ("td3", "td3"), ("a2c", "a2c"), ("ddpg", "ddpg"), ("tqc", "tqc"),
                         ("trpo", "trpo"), ("ars", "ars"), ("crossq", "crossq")):
        if f".{folder}." in module:
            return algo
    raise ValueError(f"{model_path}: cannot tell the algorithm; put a run.json with 'algo' "
                     "beside it")


def _algorithm(module: Any, algo: str) -> Any:
    """The class of ``module`` whose name is ``algo`` in any case (``crossq``: ``CrossQ``), or
    None (an algorithm class of the optional stable-baselines3 or sb3-contrib)."""
    names = {n.lower(): n for n in dir(module) if isinstance(getattr(module, n), type)}
    return getattr(module, names[algo.lower()]) if algo.lower() in names else None


def load_agent(path: str | Path, name: str | None = None) -> Policy:
    """A trained model as a policy: ``path`` is ``model.zip`` or a folder holding it.

    ``vecnormalize.pkl`` beside the model supplies the observation statistics; ``run.json``
    (written by ``python -m agents.train``) the algorithm and the environment arguments the
    agent was trained with (:data:`AGENT_ENV_KEYS`) and, for a correction trained on top of a
    law (``run.json``'s ``residual``: the law's entry point and arguments, the bound of the
    correction), that law: the result is then a :class:`~vrd_gym.policies.residual.
    ResidualPolicy` of the law and the agent. Imports stable-baselines3.
    """
    p = Path(path)
    model_path = p / "model.zip" if p.is_dir() else p
    if not model_path.is_file():
        raise ValueError(f"no model file at {model_path}")
    # a file that is not a model (empty, truncated, another zip): one clear line, before
    # anything is imported or loaded
    info = _run_info(model_path)
    _model_data(model_path)
    algo = _algo_of(model_path, info)
    # torch and stable-baselines3 are optional dependencies (the train extra): imported here,
    # when an agent is loaded, so that the package imports without them
    import torch  # noqa: PLC0415

    torch.set_num_threads(1)  # inference on small batches: threads only add overhead
    import stable_baselines3 as sb3  # noqa: PLC0415

    cls = _algorithm(sb3, algo)
    if cls is None:
        try:  # sb3-contrib's algorithms (TQC, TRPO, ARS, CrossQ), an optional dependency
            import sb3_contrib  # noqa: PLC0415
        except ImportError:
            cls = None
        else:
            cls = _algorithm(sb3_contrib, algo)
    if cls is None:
        raise ValueError(f"{model_path}: algorithm {algo!r} is not in stable-baselines3 nor "
                         "sb3-contrib")
    try:
        model = cls.load(str(model_path), device="cpu")
    except Exception as exc:  # noqa: BLE001 - whatever a damaged file makes the loader raise
        raise ValueError(f"{model_path}: not a readable {algo.upper()} model "
                         f"({type(exc).__name__}: {exc})") from None
    norm = None
    norm_path = model_path.parent / "vecnormalize.pkl"
    if norm_path.is_file():
        try:
            with open(norm_path, "rb") as fh:
                norm = pickle.load(fh)  # noqa: S301 - a file of the user's own training run
        except Exception as exc:  # noqa: BLE001 - a damaged pickle raises anything
            raise ValueError(f"{norm_path}: not a readable VecNormalize file "
                             f"({type(exc).__name__}: {exc})") from None
        if not callable(getattr(norm, "normalize_obs", None)):
            raise ValueError(f"{norm_path}: not a VecNormalize (the observation statistics); "
                             f"got {type(norm).__name__}")
        norm.training = False
    env_overrides: dict[str, Any] = {}
    repeat = stack = 1
    description = f"{algo.upper()} ({model_path})"
    if info:
        kwargs = info.get("env_kwargs") or {}
        if not isinstance(kwargs, dict):
            raise ValueError(f"{model_path.parent / 'run.json'}: env_kwargs must be an object")
        env_overrides = {k: v for k, v in kwargs.items() if k in AGENT_ENV_KEYS}
        try:
            repeat = int(info.get("action_repeat", 1))
            stack = int(info.get("frame_stack") or 1)
        except (TypeError, ValueError):
            raise ValueError(f"{model_path.parent / 'run.json'}: action_repeat and frame_stack "
                             "must be integers") from None
        steps = info.get("env_steps") or info.get("timesteps")
        if steps:
            given = env_overrides.get("spring", "vrd")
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
    agent = AgentPolicy(model, norm, name=name, env_overrides=env_overrides,
                        description=description, action_repeat=repeat, frame_stack=stack)
    residual = info.get("residual")
    if not residual:
        return agent
    # a correction trained on top of a law (agents.train --residual): the law, then the agent
    base = make_base(residual["entry_point"], residual.get("kwargs") or {})
    agent.name = f"{name} (correction)"
    return ResidualPolicy(base, agent, residual["scale"],
                          observe_base=bool(residual.get("observe_base", False)),
                          mode=str(residual.get("mode", "action")),
                          deadband=float(residual.get("deadband", 0.0)), name=name,
                          description=f"{description}, a correction (bound {residual['scale']}) "
                                      f"on {residual.get('base', base.name)}")


def shipped_agents(agents_dir: str | Path | None = DEFAULT_AGENTS_DIR,
                   env_id: str | None = None) -> dict[str, Path]:
    """The agents of ``agents_dir``: each sub-folder holding a ``model.zip``, by folder name;
    with ``env_id``, those trained on that environment only (``run.json``'s ``env_id``; a
    folder without one is the lander's, ``vrd_gym/VRDLander-v0``)."""
    if agents_dir is None:
        return {}
    d = Path(agents_dir)
    if not d.is_dir():
        return {}
    found = {sub.name: sub for sub in sorted(d.iterdir()) if (sub / "model.zip").is_file()}
    if env_id is None:
        return found
    return {name: sub for name, sub in found.items()
            if _run_info(sub / "model.zip").get("env_id", _LANDER_ENV_ID) == env_id}

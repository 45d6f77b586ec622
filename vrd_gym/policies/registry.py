"""The policies by name: a registry of ``name -> "module:attr"`` entry points.

Like Gymnasium's environment registry, each name maps to an entry point string (a class or a
factory, imported when the policy is made) and the keyword arguments it is called with, so that
the list of names imports nothing and a new policy is one :func:`register` call::

    from vrd_gym.policies import register, make_policy

    register("my-damper", "my_package.control:MyDamper", group="heuristics", gain=2.0)
    policy = make_policy("my-damper")

:func:`resolve_policies` turns what a user types (``vrd-gym evaluate --policies ...``) into
policies: registered names, the groups ``all`` (every baseline, heuristic and shipped agent),
``baselines``, ``heuristics``, ``agents``, ``oracles`` (never part of ``all``: each landing is
an optimisation), a shipped agent (a folder name of the agents folder), a model path, or a
policy of your own as ``module:attr``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .. import ENV_ID, PLANAR_ENV_ID
from .agent import DEFAULT_AGENTS_DIR, load_agent, shipped_agents
from .base import Policy, policy_from_entry_point

__all__ = [
    "GROUPS",
    "POLICY_GROUPS",
    "REGISTRY",
    "PolicySpec",
    "make_policy",
    "policy_names",
    "register",
    "resolve_policies",
]

#: The registered groups; ``all`` is the first two and the shipped agents.
GROUPS: tuple[str, ...] = ("baselines", "heuristics", "oracles")
#: Names that stand for several policies.
POLICY_GROUPS: tuple[str, ...] = ("all", "baselines", "heuristics", "agents", "oracles")


@dataclass(frozen=True)
class PolicySpec:
    """A registered policy: its name, entry point (``"module:attr"``, a Policy class or a
    factory of one), the keyword arguments of the call, its group and the environment (its
    Gymnasium id) it acts in."""

    name: str
    entry_point: str
    group: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    env_id: str = ENV_ID

    def make(self) -> Policy:
        """A new policy of this spec (its name set to the registered one)."""
        policy = policy_from_entry_point(self.entry_point, dict(self.kwargs))
        policy.name = self.name
        return policy


#: Every registered policy by name, in registration order (the order of the reports).
REGISTRY: dict[str, PolicySpec] = {}


def register(name: str, entry_point: str, *, group: str, env_id: str = ENV_ID,
             **kwargs: Any) -> PolicySpec:
    """Register ``name``: ``make_policy(name)`` calls ``entry_point`` with ``kwargs``."""
    if group not in GROUPS:
        raise ValueError(f"group = {group!r} is not one of {', '.join(GROUPS)}")
    if name in POLICY_GROUPS or not name or "," in name or ":" in name:
        raise ValueError(f"name = {name!r} must not be a group name nor hold ',' or ':'")
    if entry_point.count(":") != 1:
        raise ValueError(f"entry_point = {entry_point!r} must be 'module:attr'")
    spec = PolicySpec(name, entry_point, group, MappingProxyType(dict(kwargs)), env_id)
    REGISTRY[name] = spec
    return spec


def policy_names(group: str | None = None, env_id: str = ENV_ID) -> list[str]:
    """The registered names (of one group), in registration order."""
    return [n for n, s in REGISTRY.items()
            if s.env_id == env_id and (group is None or s.group == group)]


def make_policy(name: str) -> Policy:
    """A new policy called ``name``; ValueError lists the valid names."""
    spec = REGISTRY.get(name)
    if spec is None:
        raise ValueError(f"unknown policy {name!r}; valid: {', '.join(REGISTRY)}")
    return spec.make()


def resolve_policies(spec: str | Sequence[str],
                     agents_dir: str | Path | None = DEFAULT_AGENTS_DIR,
                     env_id: str = ENV_ID) -> list[Policy]:
    """Policies from what a user types (see the module docstring): ``spec`` is a list or a
    comma-separated string; each policy once, in the order given. ValueError names a bad entry
    and lists the valid names."""
    names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec)]
    names = [n for n in names if n]
    if not names:
        raise ValueError("no policy given")
    agents = shipped_agents(agents_dir, env_id)  # the agents trained on this environment
    out: list[Policy] = []
    seen: set[str] = set()

    def add(p: Policy) -> None:
        if p.name not in seen:
            seen.add(p.name)
            out.append(p)

    for name in names:
        if name in POLICY_GROUPS:
            groups = ("baselines", "heuristics") if name == "all" else (name,)
            for group in groups:
                for registered in policy_names(group, env_id):
                    add(make_policy(registered))
            if name in ("all", "agents"):
                for agent_name, path in agents.items():
                    add(load_agent(path, agent_name))
        elif name in REGISTRY:
            add(make_policy(name))
        elif name in agents:
            add(load_agent(agents[name], name))
        elif name.endswith(".zip") or Path(name).is_dir():
            add(load_agent(name))
        elif ":" in name:
            add(policy_from_entry_point(name, {}))
        else:
            valid = [*POLICY_GROUPS, *policy_names(env_id=env_id), *agents]
            raise ValueError(f"unknown policy {name!r}; valid: {', '.join(valid)} "
                             "or a model file (.zip) or a folder holding model.zip")
    return out


# ------------------------------------------------------------ the registered ones --
# The passive designs of Table 4 (each spring, damped and undamped) and the Eq 27 VRD.
for _spring in ("vrd", "linear", "preloaded-zero-stiffness", "preloaded"):
    for _damped in (True, False):
        register(f"passive-{_spring}" + ("" if _damped else "-undamped"),
                 "vrd_gym.policies.passive:PassiveBaseline", group="baselines",
                 spring=_spring, damped=_damped)
register("passive-vrd-eq27", "vrd_gym.policies.passive:PassiveBaseline", group="baselines",
         spring="vrd-eq27", damped=True)

# The same passive designs on every leg of the planar lander (``--env planar``).
for _spring in ("vrd", "linear", "preloaded-zero-stiffness", "preloaded"):
    for _damped in (True, False):
        register("planar-passive-" + _spring + ("" if _damped else "-undamped"),
                 "vrd_gym.policies.passive:PlanarPassiveBaseline", group="baselines",
                 env_id=PLANAR_ENV_ID, spring=_spring, damped=_damped)

# The semi-active controllers of vrd_gym.policies.heuristics (Table 2 design, default range);
# the -linear ones control a leg with Table 4's linear spring instead of the VRD (the same
# damper and ratchet): the bar for an agent trained on that leg.
register("ratchet-at-inversion", "vrd_gym.policies.heuristics:RatchetAtInversion",
         group="heuristics")
register("constant-force", "vrd_gym.policies.heuristics:ConstantForce", group="heuristics")
register("skyhook", "vrd_gym.policies.heuristics:Skyhook", group="heuristics")
register("skyhook-ratchet", "vrd_gym.policies.heuristics:Skyhook", group="heuristics",
         c_sky=2.0, ratchet=True)
register("ratchet-at-inversion-linear", "vrd_gym.policies.heuristics:RatchetAtInversion",
         group="heuristics", spring="linear",
         description="linear spring (Eq 25), passive damping, ratchet engaged at the inversion "
                     "point")
register("constant-force-linear", "vrd_gym.policies.heuristics:ConstantForce",
         group="heuristics", spring="linear",
         description="linear spring (Eq 25), damping for the constant foot force that stops "
                     "in the stroke, then ratchet")
register("skyhook-ratchet-linear", "vrd_gym.policies.heuristics:Skyhook", group="heuristics",
         c_sky=2.0, ratchet=True, spring="linear",
         description="linear spring (Eq 25), clipped skyhook, ratchet engaged at inversion")

# The oracles: the trajectory-optimised bound of each leg's damper and ratchet.
register("oracle", "vrd_gym.policies.oracle:OraclePolicy", group="oracles")
register("oracle-linear", "vrd_gym.policies.oracle:OraclePolicy", group="oracles",
         spring="linear")

# The planar three-legged lander (vrd_gym/VRDPlanarLander-v0): its controllers
# (vrd_gym.policies.planar; gains of experiments/tune_planar_heuristics.py) and its oracle
# (vrd_gym.policies.oracle.planar); its passive designs are registered above.
# `python -m experiments.tune_planar_heuristics` (24 training landings per domain of flat and
# slopes, seeds from 910000): stroke_fraction 0.6 best of 0.6-1.0; then k_rate 0 with the
# ratchets locked on the turn best of -0.2..0.1
register("planar-constant-force", "vrd_gym.policies.planar:PlanarConstantForce",
         group="heuristics", env_id=PLANAR_ENV_ID, stroke_fraction=0.6)
register("planar-levelling", "vrd_gym.policies.planar:PlanarLevelling", group="heuristics",
         env_id=PLANAR_ENV_ID, stroke_fraction=0.6, k_rate=0.0, lock_on_turn=True)
# the constant-force law with the ratchets engaged from touchdown, as the oracle's schedules
# mostly do (its stroke_fraction is planar-constant-force's tuned 0.6)
register("planar-constant-force-locked", "vrd_gym.policies.planar:PlanarConstantForceLocked",
         group="heuristics", env_id=PLANAR_ENV_ID, stroke_fraction=0.6)
register("planar-oracle", "vrd_gym.policies.oracle.planar:PlanarOraclePolicy", group="oracles",
         env_id=PLANAR_ENV_ID)

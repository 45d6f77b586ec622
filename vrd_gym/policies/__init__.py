"""The policies of the lander, and the one way to run them: :func:`rollout`.

* :mod:`~vrd_gym.policies.base`: the :class:`Policy` interface (``act``, ``reset``, the
  environment settings it needs, the planning hook of a policy that knows the episode's
  parameters);
* :mod:`~vrd_gym.policies.passive`: the paper's passive designs (Table 4's springs, damped
  or not);
* :mod:`~vrd_gym.policies.heuristics`: the semi-active controllers written from the physics;
* :mod:`~vrd_gym.policies.agent`: trained stable-baselines3 agents (stable-baselines3 imported
  only when one is loaded);
* :mod:`~vrd_gym.policies.residual`: a trained, bounded correction on top of a law
  (:class:`ResidualPolicy`, and the training environments' wrappers);
* :mod:`~vrd_gym.policies.oracle`: the trajectory-optimised bound of a leg's actuators;
* :mod:`~vrd_gym.policies.registry`: the names (``make_policy("constant-force")``) and what a
  user may type (:func:`resolve_policies`);
* :mod:`~vrd_gym.policies.episodes`: :func:`rollout`, a policy or an action schedule on a batch
  of landings through the native vector environment.
"""

from .agent import AgentPolicy, load_agent, shipped_agents
from .base import ConstantPolicy, Policy
from .episodes import Rollout, join_rollouts, rollout
from .heuristics import ConstantForce, HeuristicPolicy, RatchetAtInversion, Skyhook
from .oracle import OraclePolicy, OracleSettings
from .passive import PassiveBaseline, passive_name
from .registry import (
    POLICY_GROUPS,
    REGISTRY,
    PolicySpec,
    make_policy,
    policy_names,
    register,
    resolve_policies,
)
from .residual import ResidualPolicy, ResidualWrapper, residual_vec_env

__all__ = [
    "POLICY_GROUPS",
    "REGISTRY",
    "AgentPolicy",
    "ConstantForce",
    "ConstantPolicy",
    "HeuristicPolicy",
    "OraclePolicy",
    "OracleSettings",
    "PassiveBaseline",
    "Policy",
    "PolicySpec",
    "RatchetAtInversion",
    "ResidualPolicy",
    "ResidualWrapper",
    "Rollout",
    "Skyhook",
    "join_rollouts",
    "load_agent",
    "make_policy",
    "passive_name",
    "policy_names",
    "register",
    "residual_vec_env",
    "resolve_policies",
    "rollout",
    "shipped_agents",
]

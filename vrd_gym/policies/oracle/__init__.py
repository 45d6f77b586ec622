"""The oracle: the best landing any controller with these actuators achieves, found by
trajectory optimisation.

The theoretical best of Eq 30 (a constant deceleration over the whole stroke) is a bound no real
leg reaches: the leg's own mass hitting the ground, the drum's preload and the ground's
compliance set a floor above it. The oracle gives the real bound of the environment's actuator
set (the semi-active hinge damper and the ratchet): it knows every parameter of the episode,
plans the whole landing open loop and maximises the environment's own return, so it is judged
by exactly the metric the agents are.

The room holds

* :mod:`~vrd_gym.policies.oracle.schedule`: the bases (the realised actions of the leg's
  heuristic controllers on this very landing, and constant-force plans computed from the
  episode's parameters) and the parametrised schedule around a base (a damping offset through
  ``n_knots`` knots over the deceleration phase, scaling the damper's force or shifting its
  command, and a shift of the ratchet's engagement); a zero offset gives back the base, and
  every base is a candidate, so the oracle is never worse than the best heuristic on the same
  landing;
* :mod:`~vrd_gym.policies.oracle.optimiser`: CMA-ES over those schedules (seeded), every
  generation one rollout of the vector environment;
* :mod:`~vrd_gym.policies.oracle.cache`: the results on disk, one JSON file per landing, keyed
  by the parameters, the environment's return-relevant settings, the optimiser's settings and
  the code's version, in ``$VRD_GYM_CACHE/oracle`` or ``.cache/oracle`` at the repository root;
* :mod:`~vrd_gym.policies.oracle.policy`: :class:`OraclePolicy`, which replays the optimised
  schedule of each episode (registered as ``oracle`` for the VRD leg and ``oracle-linear`` for
  the linear spring's).

The oracle of every landing of the benchmark's suite: ``vrd-gym oracle --episodes 20``.
"""

from .cache import OracleResult, cache_dir, code_version
from .optimiser import oracle_key, oracle_schedule, oracle_schedules
from .policy import OraclePolicy
from .schedule import BaseSchedule, Schedule, base_schedules, constant_force_plan, hat_weights
from .settings import DEFAULT_ORACLE_EPISODES, ORACLE_ENV_KEYS, OracleSettings, oracle_env

__all__ = [
    "DEFAULT_ORACLE_EPISODES",
    "ORACLE_ENV_KEYS",
    "BaseSchedule",
    "OraclePolicy",
    "OracleResult",
    "OracleSettings",
    "Schedule",
    "base_schedules",
    "cache_dir",
    "code_version",
    "constant_force_plan",
    "hat_weights",
    "oracle_env",
    "oracle_key",
    "oracle_schedule",
    "oracle_schedules",
]

"""Tune the planar controllers' gains on the training seeds of ``flat`` and ``slopes``.

The gains of :class:`~vrd_gym.policies.planar.PlanarConstantForce` (``stroke_fraction``) and
:class:`~vrd_gym.policies.planar.PlanarLevelling` (``k_rate``, ``lock_on_turn``) are chosen by
a grid search on landings of the ``flat`` and ``slopes`` domains seeded from
:data:`TRAINING_SEED` (far from every seed of the benchmark's ``planar`` suite, which this
script never runs): the gain with the best mean return over both domains' landings wins. The
registered defaults (``vrd_gym/policies/registry.py``) are this script's result::

    python -m experiments.tune_planar_heuristics               # 24 landings per domain
    python -m experiments.tune_planar_heuristics --episodes 4  # a smoke run
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from typing import Any

import numpy as np

from vrd_gym import PLANAR_ENV_ID
from vrd_gym.envs.planar import PlanarEnvConfig
from vrd_gym.policies import Policy, rollout
from vrd_gym.policies.planar import PlanarConstantForce, PlanarLevelling

#: The training landings: episode i of domain d is seeded TRAINING_SEED + 10000 k_d + i.
TRAINING_SEED = 910_000
TRAINING_DOMAINS = ("flat", "slopes")
STROKE_FRACTIONS = (0.6, 0.7, 0.8, 0.9, 1.0)
K_RATES = (-0.2, -0.1, -0.05, -0.02, 0.0, 0.02, 0.05, 0.1)


def mean_return(policy: Policy, episodes: int) -> float:
    """The mean return over the training landings of both domains."""
    returns = []
    for k, domain in enumerate(TRAINING_DOMAINS):
        run = rollout(policy, PlanarEnvConfig(domain=domain), n_episodes=episodes,
                      seed=TRAINING_SEED + 10_000 * k, env=PLANAR_ENV_ID)
        returns.append(run.returns)
    return float(np.concatenate(returns).mean())


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=24,
                    help="training landings per domain (default 24)")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes: must be at least 1; got {args.episodes}")
    t0 = time.perf_counter()
    cf = {f: mean_return(PlanarConstantForce(stroke_fraction=f), args.episodes)
          for f in STROKE_FRACTIONS}
    best_f = max(cf, key=cf.__getitem__)
    lev = {(k, lock): mean_return(PlanarLevelling(stroke_fraction=best_f, k_rate=k,
                                                  lock_on_turn=lock), args.episodes)
           for k, lock in itertools.product(K_RATES, (True, False))}
    best_k, best_lock = max(lev, key=lev.__getitem__)
    result = {
        "training_seed": TRAINING_SEED, "domains": list(TRAINING_DOMAINS),
        "episodes_per_domain": args.episodes,
        "planar-constant-force": {"stroke_fraction": best_f, "mean_return": cf[best_f],
                                  "grid": {str(f): r for f, r in cf.items()}},
        "planar-levelling": {"stroke_fraction": best_f, "k_rate": best_k,
                             "lock_on_turn": best_lock, "mean_return": lev[best_k, best_lock],
                             "grid": {f"k_rate={k:g},lock_on_turn={lock}": r
                                      for (k, lock), r in lev.items()}},
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(f"training landings: {args.episodes} per domain of {', '.join(TRAINING_DOMAINS)}, "
              f"seeds from {TRAINING_SEED}")
        print("planar-constant-force: " + ", ".join(
            f"f={f:g}: {r:.3f}" for f, r in cf.items()) + f"  -> stroke_fraction={best_f:g}")
        print("planar-levelling (stroke_fraction "
              f"{best_f:g}): " + ", ".join(f"k={k:g}/{'lock' if lock else 'free'}: {r:.3f}"
                                           for (k, lock), r in lev.items()))
        print(f"  -> k_rate={best_k:g}, lock_on_turn={best_lock} "
              f"(mean return {lev[best_k, best_lock]:.3f}); {result['wall_time_s']} s")
    return result


if __name__ == "__main__":
    main()

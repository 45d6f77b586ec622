"""Random actions over the extremes of the planar lander's domains: no value may be non-finite.

    python -m experiments.random_steps_planar [--steps 1000000] [--envs 64] [--seed 0] [--json]

For each named domain of ``vrd_gym/VRDPlanarLander-v0`` (``PLANAR_DOMAINS``), every drawn range
is replaced by a choice of its two ends, so that every episode lands at a corner of the domain
(the steepest slopes both ways with the fastest drift, pitch and pitch rate, the extremes of
gravity, touchdown speed, soil and friction, together); the actions are uniform in [-1, 1] with
one step in four a bang-bang extreme (every component +-1). The native vector environment runs
``--envs`` landers with next-step autoreset, sensor noise on (the default), the steps split
evenly over the domains. Checked at every step: the observations, rewards and every value of
every final info are finite (the infos' undefined entries are inf by design and counted apart;
NaN never), the state stays finite (the environment raises otherwise, counted as a failure),
and each episode's rewards add up to its ``episode_return`` within 1e-9. Prints one row per
domain and exits with status 1 if anything failed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import numpy as np

from vrd_gym.envs.planar import PLANAR_DOMAINS
from vrd_gym.envs.planar.vector import VRDPlanarLanderVectorEnv
from vrd_gym.simulation import SimulationError

RETURN_TOLERANCE = 1e-9


def extreme_domain(name: str) -> dict[str, Any]:
    """Domain ``name`` with every (low, high) range replaced by the choice of its ends."""
    out: dict[str, Any] = {}
    for key, value in PLANAR_DOMAINS[name].items():
        out[key] = {"choices": [value[0], value[1]]} if isinstance(value, tuple) else value
    return out


def run_domain(name: str, steps: int, n_envs: int, seed: int) -> dict[str, Any]:
    envs = VRDPlanarLanderVectorEnv(n_envs, domain=extreme_domain(name))
    rng = np.random.default_rng(seed)
    obs, _ = envs.reset(seed=seed)
    n_steps = max(1, steps // n_envs)
    sums = np.zeros(n_envs)
    counts = {"steps": 0, "episodes": 0, "nonfinite_obs": 0, "nonfinite_rewards": 0,
              "nan_in_info": 0, "inf_in_info": 0, "return_mismatch": 0, "simulation_errors": 0,
              "failed": 0, "departed": 0, "tipped_over": 0, "crashed": 0}
    worst = 0.0
    t0 = time.perf_counter()
    for k in range(n_steps):
        a = rng.uniform(-1.0, 1.0, (n_envs, 4))
        if k % 4 == 3:
            a = np.sign(a)
        try:
            obs, rew, term, trunc, info = envs.step(a)
        except SimulationError:
            counts["simulation_errors"] += 1
            obs, _ = envs.reset()
            sums[:] = 0.0
            continue
        counts["steps"] += n_envs
        counts["nonfinite_obs"] += int((~np.isfinite(obs)).any(axis=1).sum())
        counts["nonfinite_rewards"] += int((~np.isfinite(rew)).sum())
        sums += rew
        done = term | trunc
        if done.any():
            for i in np.flatnonzero(done):
                counts["episodes"] += 1
                for key, v in info.items():
                    if key.startswith("_") or v.dtype == np.bool_:
                        continue
                    x = float(v[i])
                    counts["nan_in_info"] += int(math.isnan(x))
                    counts["inf_in_info"] += int(math.isinf(x))
                ret = float(info["episode_return"][i])
                err = abs(sums[i] - ret) / max(1.0, abs(ret))
                worst = max(worst, err)
                counts["return_mismatch"] += int(not err <= RETURN_TOLERANCE)
                for key in ("failed", "departed", "tipped_over", "crashed"):
                    counts[key] += int(info[key][i])
            sums[done] = 0.0  # (the next step autoresets them with reward 0)
    counts["seconds"] = time.perf_counter() - t0
    counts["worst_return_error"] = worst
    envs.close()
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000, help="lander-steps in all")
    parser.add_argument("--envs", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps = {args.steps} must be at least 1")
    if args.envs < 1:
        parser.error(f"--envs = {args.envs} must be at least 1")
    names = list(PLANAR_DOMAINS)
    results = {name: run_domain(name, args.steps // len(names), args.envs, args.seed + 1000 * k)
               for k, name in enumerate(names)}
    bad_keys = ("nonfinite_obs", "nonfinite_rewards", "nan_in_info", "return_mismatch",
                "simulation_errors")
    ok = all(r[key] == 0 for r in results.values() for key in bad_keys)
    if args.json:
        print(json.dumps({"ok": ok, "domains": results}, indent=2))
    else:
        print(f"{'domain':<12} {'steps':>9} {'episodes':>8} {'non-finite':>10} {'NaN info':>8} "
              f"{'return err':>10} {'sim errors':>10} {'failed':>7} {'departed':>8} {'s':>6}")
        for name, r in results.items():
            print(f"{name:<12} {r['steps']:>9} {r['episodes']:>8} "
                  f"{r['nonfinite_obs'] + r['nonfinite_rewards']:>10} {r['nan_in_info']:>8} "
                  f"{r['worst_return_error']:>10.2g} {r['simulation_errors']:>10} "
                  f"{r['failed']:>7} {r['departed']:>8} {r['seconds']:>6.1f}")
        total = sum(r["steps"] for r in results.values())
        print(f"{total} random steps: " + ("no non-finite value" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""The friction lock: from which ground friction a foot sticks and the leg cannot compress.

    python -m experiments.friction_lock [--episodes 200] [--json]

Prints (docs/model.md §10):

* the wedge of Table 2's leg: ``cot|theta_0|`` (the massless leg's bound) and the exact
  sticking friction ``mu* = cot|theta_0| (1 - m_l a / (s M_t))`` of a foot that sticks from
  touchdown (``LanderParams.sticking_friction``), and the simulated threshold with a vanishing
  friction band (the leg's largest deflection just below and just above ``mu*``);
* the nominal drop with the ratchet engaged from touchdown, over the ground friction, with the
  default friction band: the deceleration space, the leg's largest deflection, the rebound and
  the environment's ``friction_locked``;
* the benchmark's ``table5`` group (its ``--episodes`` seeded landings, friction drawn from
  0 to 0.6): the share of landings locked by friction under the passive VRD leg and the
  constant-force heuristic (the same landings for both: locking is the model's, not a
  policy's), and the share over bins of the friction.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence

import numpy as np

from vrd_gym.benchmark import SUITE
from vrd_gym.envs import EnvConfig
from vrd_gym.params import LanderParams
from vrd_gym.policies import make_policy, rollout
from vrd_gym.simulation import simulate_drop

#: The ground frictions of the nominal scan.
FRICTIONS = (0.0, 0.3, 0.4, 0.5, 0.54, 0.55, 0.56, 0.58, 0.6, 0.7)
#: The policies of the table5 count.
POLICIES = ("passive-vrd", "constant-force")


def wedge(p: LanderParams) -> dict[str, float]:
    """cot|theta_0|, mu*, and the largest leg deflection [rad] of the drop just below and just
    above mu* with a vanishing friction band (1e-9 m/s)."""
    mu = p.sticking_friction
    out = {"rest_angle_deg": math.degrees(p.rest_angle_rad),
           "cot_rest_angle": 1.0 / math.tan(abs(p.rest_angle_rad)), "sticking_friction": mu}
    for name, m in (("deflection_below_rad", mu - 1e-3), ("deflection_above_rad", mu + 1e-3)):
        r = simulate_drop(p.replace(ground_friction=m, friction_velocity_tolerance_m_s=1e-9),
                          duration_s=0.3, record_every=1)
        out[name] = float(np.max(np.abs(r.phi)))
    return out


def nominal_scan(frictions: Sequence[float] = FRICTIONS) -> list[dict[str, float | bool]]:
    """The nominal drop with the ratchet from touchdown (1.5 s) at each ground friction, and
    the environment's friction_locked for the passive VRD leg's episode on it."""
    rows = []
    for mu in frictions:
        p = LanderParams(ground_friction=mu)
        m = simulate_drop(p, ratchet=True, duration_s=1.5, record_every=None).metrics
        info = rollout(make_policy("passive-vrd"), EnvConfig(params=p), parallel=False).infos[0]
        rows.append({"ground_friction": mu, "Y_d_m": m.Y_d, "max_deflection_rad": m.max_deflection,
                     "deflection_over_stroke": m.max_deflection / p.stroke_angle_rad,
                     "rebound_m": m.rebound_height, "friction_locked": info["friction_locked"]})
    return rows


def table5_share(episodes: int) -> dict[str, object]:
    """The share of the table5 group's landings locked by friction, per policy and per bin of
    the ground friction (0.1 wide)."""
    sc = SUITE["table5"].scenarios[0]
    out: dict[str, object] = {"episodes": episodes, "seed": sc.seed}
    locked_by: dict[str, np.ndarray] = {}
    mu = np.zeros(0)
    share = np.zeros(0)
    params: list = []
    for name in POLICIES:
        run = rollout(make_policy(name), scenario=sc, n_episodes=episodes)
        locked_by[name] = np.array([bool(i["friction_locked"]) for i in run.infos])
        if name == POLICIES[0]:
            params = list(run.params)
            mu = np.array([p.ground_friction for p in params])
            share = np.array([i["max_deflection"] / p.stroke_angle_rad
                              for i, p in zip(run.infos, params, strict=True)])
    out["locked"] = {name: int(v.sum()) for name, v in locked_by.items()}
    out["same_landings"] = len({tuple(v) for v in locked_by.values()}) == 1
    first = locked_by[POLICIES[0]]
    edges = np.round(np.arange(0.0, 0.61, 0.1), 2)
    out["bins"] = [{"friction": f"{lo:.1f}-{hi:.1f}", "landings": int(sel.sum()),
                    "locked": int(first[sel].sum())}
                   for lo, hi in zip(edges[:-1], edges[1:], strict=True)
                   for sel in [(mu >= lo) & (mu < hi if hi < 0.6 else mu <= hi)]]
    out["lowest_locked_friction"] = float(mu[first].min()) if first.any() else math.nan
    out["highest_unlocked_friction"] = float(mu[~first].max()) if (~first).any() else math.nan
    if first.any():
        low = params[int(np.flatnonzero(first)[np.argmin(mu[first])])]
        out["lowest_locked_landing"] = {"lander_mass_kg": low.lander_mass_kg,
                                        "gravity_m_s2": low.gravity_m_s2,
                                        "ground_stiffness_N_per_m": low.ground_stiffness_N_per_m}
    out["deflection_over_stroke_locked"] = [float(share[first].min()), float(share[first].max())] \
        if first.any() else []
    out["deflection_over_stroke_unlocked_min"] = float(share[~first].min()) \
        if (~first).any() else math.nan
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.friction_lock",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, metavar="N",
                        help="landings of the table5 group (default 200, the benchmark's)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    result = {"wedge": wedge(LanderParams()), "nominal": nominal_scan(),
              "table5": table5_share(args.episodes)}
    if args.json:
        print(json.dumps(result, allow_nan=False, default=float))
        return 0
    w = result["wedge"]
    print(f"Table 2 leg: theta_0 = {w['rest_angle_deg']:.2f} deg, cot|theta_0| = "
          f"{w['cot_rest_angle']:.4f}; sticking friction mu* = {w['sticking_friction']:.4f} "
          f"(leg deflection with a vanishing friction band: {w['deflection_below_rad']:.2e} rad "
          f"at mu* - 0.001, {w['deflection_above_rad']:.2e} rad at mu* + 0.001)")
    print("\nnominal drop, ratchet from touchdown, default friction band:")
    print(f"{'mu':>6} {'Y_d [m]':>8} {'defl/stroke':>11} {'rebound [m]':>11}  friction_locked")
    for r in result["nominal"]:
        print(f"{r['ground_friction']:>6.2f} {r['Y_d_m']:>8.4f} "
              f"{r['deflection_over_stroke']:>11.4f} {r['rebound_m']:>11.3f}  "
              f"{r['friction_locked']}")
    t = result["table5"]
    n = t["episodes"]
    print(f"\ntable5 group ({n} landings from seed {t['seed']}, friction 0-0.6): locked "
          + ", ".join(f"{k} {v} ({100.0 * v / n:.1f} %)" for k, v in t["locked"].items())
          + ("; the same landings for every policy" if t["same_landings"] else ""))
    print(f"lowest friction of a locked landing {t['lowest_locked_friction']:.3f} "
          f"({t.get('lowest_locked_landing')}), highest of one that stroked "
          f"{t['highest_unlocked_friction']:.3f}")
    if t["deflection_over_stroke_locked"]:
        lo, hi = t["deflection_over_stroke_locked"]
        print(f"leg deflection / stroke: locked {lo:.4f}-{hi:.4f}, the others from "
              f"{t['deflection_over_stroke_unlocked_min']:.4f}")
    for b in t["bins"]:
        share = 100.0 * b["locked"] / b["landings"] if b["landings"] else math.nan
        print(f"  friction {b['friction']}: {b['locked']:3d} of {b['landings']:3d} locked "
              f"({share:.0f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

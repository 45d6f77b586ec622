"""Why the planar benchmark's landings fail: are the failure flags real, and which touchdown
condition drives them, and the friction window of the sloped domains (docs/planar_env.md, "The
friction window").

1. Run-on check: the first 16 seeded landings (seeds 100-115, as ``rollout(..., seed=100)``
   draws them) of ``slopes`` and ``lunar``, passive (dampers open) and with the ratchets
   engaged, simulated for 3 s, past the point where the environment would end: does every
   flagged tip-over end with the lander past 90 deg of pitch and its chassis on the ground?
2. Ablation: 48 seeded landings per variant of each domain (a condition set to 0, every range
   halved, the slope or the foot friction of the domains' first definition), 1.5 s: the share
   that tips over or crashes.
3. The friction window: a vertical, level touchdown (Table 2, the ratchets engaged from
   touchdown, 1 s) on slopes of 0, +-10 and +-15 deg over the foot friction: does it fail,
   and how far does each leg stroke (its largest deflection over its stroke angle)? A leg that
   barely turns is locked by its foot's friction (docs/model.md §10).

    python -m experiments.planar_failure_audit [--landings 16] [--ablation-landings 48]
"""

from __future__ import annotations

import argparse

import numpy as np

from vrd_gym.envs.planar.domain import PLANAR_DOMAINS, PlanarDomain
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.simulation_planar import simulate_planar_batch

SEED = 100
#: The slopes [deg] and foot frictions of the friction-window scan.
WINDOW_SLOPES_DEG = (-15.0, -10.0, 0.0, 10.0, 15.0)
WINDOW_FRICTIONS = (0.1, 0.2, 0.3, 0.35, 0.38, 0.42, 0.5, 0.6)


def draws(spec, n):
    domain = PlanarDomain(spec)
    return [domain.sample(np.random.default_rng(SEED + i)) for i in range(n)]


def run_on(name, n=16):
    params = draws(name, n)
    for ratchet in (False, True):
        ms = simulate_planar_batch(params, duration_s=3.0, ratchet=ratchet)
        tipped = [m for m in ms if m.tipped_over]
        real = [m for m in tipped if m.crashed and np.degrees(m.max_pitch) > 90.0]
        failed = sum(m.tipped_over or m.crashed for m in ms)
        pitch = [np.degrees(m.max_pitch) for m in tipped]
        print(f"{name:8s} {'ratchets' if ratchet else 'passive':8s} failed {failed:2d}/{n}, "
              f"tipped {len(tipped):2d}, of which past 90 deg and crashed {len(real):2d}; "
              f"max pitch of the tipped {min(pitch, default=np.nan):.0f}-"
              f"{max(pitch, default=np.nan):.0f} deg")


def ablation(name, n=48):
    base = dict(PLANAR_DOMAINS[name])
    variants = {
        "as defined": {},
        "drop 0.3 m": {"drop_height_m": 0.3},
        "no pitch rate": {"touchdown_pitch_rate_deg_s": 0.0},
        "slope only": {"touchdown_pitch_rate_deg_s": 0.0, "touchdown_pitch_deg": 0.0,
                       "touchdown_horizontal_velocity_m_s": 0.0},
        "level ground": {"slope_deg": 0.0},
        "every range halved": {"slope_deg": (-7.5, 7.5), "touchdown_pitch_rate_deg_s": (-15, 15),
                               "touchdown_pitch_deg": (-5, 5),
                               "touchdown_horizontal_velocity_m_s": (-0.25, 0.25)},
        "slopes to 15 deg": {"slope_deg": (-15.0, 15.0)},
        "friction 0.3-0.6": {"ground_friction": (0.3, 0.6)},
    }
    for label, change in variants.items():
        params = draws({**base, **change}, n)
        row = []
        for ratchet in (False, True):
            ms = simulate_planar_batch(params, duration_s=1.5, ratchet=ratchet)
            row.append(sum(m.tipped_over or m.crashed for m in ms))
        print(f"{name:8s} {label:20s} failed passive {row[0]:2d}/{n}, ratchets {row[1]:2d}/{n}")


def friction_window(slopes=WINDOW_SLOPES_DEG, frictions=WINDOW_FRICTIONS):
    """Rows (slope, friction, failed, leg 1's and legs 2-3's deflection over the stroke)."""
    params = [PlanarLanderParams().replace(slope_deg=a).with_leg(ground_friction=mu)
              for a in slopes for mu in frictions]
    ms = simulate_planar_batch(params, duration_s=1.0, ratchet=True)
    return [(p.slope_deg, p.leg.ground_friction, bool(m.tipped_over or m.crashed),
             m.max_deflection_leg1, m.max_deflection_legs23)
            for p, m in zip(params, ms, strict=True)]


def print_friction_window(rows) -> None:
    print("friction window: vertical level touchdown, ratchets engaged; per friction "
          "'ok'/'FAIL' and leg 1 / legs 2-3 deflection over stroke")
    for slope in dict.fromkeys(r[0] for r in rows):
        cells = [f"{mu:.2f} {'FAIL' if failed else 'ok  '} {d1:.2f}/{d23:.2f}"
                 for a, mu, failed, d1, d23 in rows if a == slope]
        print(f"  slope {slope:+5.1f} deg: " + " | ".join(cells))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--landings", type=int, default=16,
                        help="seeded landings of the run-on check per domain (default 16)")
    parser.add_argument("--ablation-landings", type=int, default=48,
                        help="seeded landings per variant of the ablation (default 48)")
    args = parser.parse_args(argv)
    for option, value in (("--landings", args.landings),
                          ("--ablation-landings", args.ablation_landings)):
        if value < 1:
            parser.error(f"{option} must be at least 1; got {value}")
    print_friction_window(friction_window())
    for domain in ("slopes", "lunar"):
        run_on(domain, args.landings)
    for domain in ("slopes", "lunar"):
        ablation(domain, args.ablation_landings)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

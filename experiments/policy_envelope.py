"""The landing-stability envelope of each planar policy, run in the planar environment.

    python -m experiments.policy_envelope [--out results/policy_envelope] [--grid 9]
        [--policies planar-passive-vrd,planar-constant-force,planar-levelling,
                    planar-constant-force-locked,planar-oracle]
        (names, or trained agents' folders)
        [--figure docs/figures/policy_envelope.png] [--backend ray] [--json] [--no-cache]

The physics issue's envelope (:mod:`experiments.stability_envelope`: slope x horizontal
velocity and slope x pitch, a 0.3 m drop, friction 0.3, the paper's ground) computed for
policies: every cell's touchdown is one landing of ``vrd_gym/VRDPlanarLander-v0`` (its default
actuator lag, pawl delay and sensor noise; episode ``i`` of a chart seeded ``--seed + i``), run
by :func:`vrd_gym.policies.rollout` on the native vector environment. A cell is safe when the
landing ends without tip-over, crash or bottom-out (``landed`` in the info). The safe area is
the number of safe cells times the cell's area (deg x m/s, deg x deg); the table gives each
policy's area against the passive VRD's. The oracle runs with the reduced settings
:data:`ENVELOPE_ORACLE` (fewer generations: an optimisation per cell), never worse than the
heuristics on a cell's landing all the same (their schedules are its bases). Results are cached
under ``--out``/cache keyed by every setting and the code's version.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.stability_envelope import CHARTS, Grid
from vrd_gym import PLANAR_ENV_ID
from vrd_gym.atomic import atomic_write_text
from vrd_gym.benchmark.backend import make_backend
from vrd_gym.envs.planar import PlanarEnvConfig
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.policies import Policy, resolve_policies, rollout
from vrd_gym.policies.oracle.planar import (
    PlanarOraclePolicy,
    PlanarOracleSettings,
    code_version,
    planar_oracle_results,
)

DEFAULT_POLICIES = ("planar-passive-vrd", "planar-constant-force", "planar-levelling",
                    "planar-constant-force-locked",
                    "planar-oracle")
#: The oracle's settings in the envelope (one optimisation per cell).
ENVELOPE_ORACLE = PlanarOracleSettings(max_generations=4, popsize=8, n_start_bases=1)


def base_params(drop_height_m: float = 0.3, friction: float = 0.3) -> PlanarLanderParams:
    return PlanarLanderParams().with_leg(drop_height_m=drop_height_m, ground_friction=friction)


def cells(grid: Grid, chart: str, base: PlanarLanderParams) -> list[PlanarLanderParams]:
    """The touchdown of every cell of ``chart``, slope-major."""
    name = CHARTS[chart]
    return [base.replace(slope_deg=float(a), **{name: float(v)})
            for a in grid.slopes_deg for v in grid.axis(chart)]


def landed(policy: Policy, params: list[PlanarLanderParams], config: PlanarEnvConfig,
           seed: int, backend: Any = None) -> np.ndarray:
    """Whether each landing of ``params`` (episode i seeded ``seed + i``) landed."""
    if isinstance(policy, PlanarOraclePolicy):
        cfg = policy.env_config(config)
        results = planar_oracle_results([(p, cfg, seed + i) for i, p in enumerate(params)],
                                        policy.settings, cache=policy.cache, backend=backend,
                                        progress=policy.progress, label="envelope oracle")
        return np.array([bool(r.info["landed"]) for r in results])
    run = rollout(policy, config, params=params, seed=seed, env=PLANAR_ENV_ID)
    return np.array([bool(i["landed"]) for i in run.infos])


def policy_envelope(policies: Sequence[Policy], grid: Grid, base: PlanarLanderParams,
                    seed: int = 0, backend: Any = None) -> dict[str, Any]:
    """Every policy's safe cells per chart, its safe area and its ratio to the first policy's
    (the passive VRD by default)."""
    config = PlanarEnvConfig()
    out: dict[str, Any] = {"policies": {}, "grid": {"slopes_deg": list(grid.slopes_deg),
                                                      **{c: list(grid.axis(c)) for c in CHARTS}}}
    ds = grid.spacing(grid.slopes_deg)
    for policy in policies:
        row: dict[str, Any] = {}
        for chart in CHARTS:
            safe = landed(policy, cells(grid, chart, base), config, seed, backend)
            safe = safe.reshape(len(grid.slopes_deg), len(grid.axis(chart)))
            row[chart] = {"safe": safe.astype(int).tolist(),
                          "area": float(safe.sum() * ds * grid.spacing(grid.axis(chart)))}
        out["policies"][policy.name] = row
    ref = out["policies"][policies[0].name]
    for row in out["policies"].values():
        for chart in CHARTS:
            a0 = ref[chart]["area"]
            row[chart]["ratio_to_first"] = row[chart]["area"] / a0 if a0 > 0 else None
    return out


def plot(result: dict[str, Any], path: Path) -> None:
    """Every policy's safe region boundary on both charts (a contour at one half)."""
    # matplotlib is an optional dependency (the plot extra)
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), dpi=80)
    slopes = np.array(result["grid"]["slopes_deg"])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    labels = {"horizontal_velocity": "horizontal velocity [m/s]", "pitch": "pitch [deg]"}
    for ax, chart in zip(axes, CHARTS, strict=True):
        other = np.array(result["grid"][chart])
        for k, (name, row) in enumerate(result["policies"].items()):
            safe = np.array(row[chart]["safe"], dtype=float)
            c = colours[k % len(colours)]
            if 0 < safe.sum() < safe.size:
                ax.contour(slopes, other, safe.T, levels=[0.5], colors=[c],
                           linewidths=1.5 + 0.5 * (k == 0))
            ax.plot([], [], color=c, label=f"{name} ({row[chart]['area']:.3g})")
        ax.set_xlabel("slope [deg] (> 0: leg 1 downhill)")
        ax.set_ylabel(labels[chart])
        ax.legend(fontsize=6, loc="lower left", title="safe area", title_fontsize=6)
    fig.suptitle("Safe touchdowns (no tip-over, crash or bottom-out): inside each boundary",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def _model_file(path: Path) -> Path:
    return path / "model.zip" if path.is_dir() else path


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(prog="python -m experiments.policy_envelope",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/policy_envelope"))
    ap.add_argument("--grid", type=int, default=9, help="cells per axis (default 9)")
    ap.add_argument("--policies", default=",".join(DEFAULT_POLICIES),
                    help="comma-separated planar policies; the first is the reference")
    ap.add_argument("--figure", type=Path, default=None, help="also write the figure here")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--backend", choices=("local", "ray"), default="local",
                    help="where the oracle's optimisations run")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    ap.add_argument("--no-cache", action="store_true")
    args = ap.parse_args(argv)
    if args.grid < 2:
        ap.error(f"--grid: must be at least 2; got {args.grid}")
    names = [n.strip() for n in args.policies.split(",") if n.strip()]
    try:  # registered names, or trained agents' folders (agents.train --env-id ...planar)
        policies = resolve_policies(names, env_id=PLANAR_ENV_ID)
    except ValueError as exc:
        ap.error(f"--policies: {exc}")
    for p in policies:
        if isinstance(p, PlanarOraclePolicy):
            p.settings, p.progress = ENVELOPE_ORACLE, False
            if args.no_cache:
                p.cache = False
    grid = Grid.regular(args.grid, args.grid, args.grid)
    base = base_params()
    # a trained agent's folder is keyed by its model's bytes (a retrained one is a new key)
    models = {n: hashlib.sha256(_model_file(Path(n)).read_bytes()).hexdigest()[:16]
              for n in names if _model_file(Path(n)).is_file()}
    settings = {"grid": args.grid, "policies": names, "models": models, "seed": args.seed,
                "base": base.to_dict(), "code": code_version()}
    key = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()) \
        .hexdigest()[:16]
    cache = args.out / "cache" / f"{key}.json"
    t0 = time.perf_counter()
    if cache.is_file() and not args.no_cache:
        result = json.loads(cache.read_text())
    else:
        backend = None
        if args.backend == "ray":
            # Ray is optional (the ray extra); the benchmark's backend runs the optimisations
            backend = make_backend("ray")
        result = policy_envelope(policies, grid, base, args.seed, backend)
        result["wall_time_s"] = round(time.perf_counter() - t0, 1)
        atomic_write_text(cache, json.dumps(result))
    plot(result, args.out / "policy_envelope.png")
    if args.figure is not None:
        plot(result, args.figure)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{'policy':<24} {'area (slope x vx) [deg m/s]':>28} {'ratio':>6} "
              f"{'area (slope x pitch) [deg^2]':>29} {'ratio':>6}")
        for name, row in result["policies"].items():
            h, p = row["horizontal_velocity"], row["pitch"]

            def r(x: float | None) -> str:
                return "n/a" if x is None else f"{x:.2f}"
            print(f"{name:<24} {h['area']:>28.3f} {r(h['ratio_to_first']):>6} "
                  f"{p['area']:>29.3f} {r(p['ratio_to_first']):>6}")
        print(f"ratio: to {names[0]}'s area; {args.grid}x{args.grid} cells per chart; computed "
              f"in {result.get('wall_time_s', 0)} s (cache {cache})", file=sys.stderr)
    return result


if __name__ == "__main__":
    main()

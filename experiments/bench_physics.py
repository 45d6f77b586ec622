"""Speed of the physics kernel, measured in one run against a reference measured in the same run.

    python -m experiments.bench_physics [--repeats 5] [--json]

Prints substeps per second of the batched kernel at N = 1 and N = 1024 (and nanoseconds per
lander-substep; N = 1024 as ``LanderBatch`` steps it by default, on several threads when they are
faster, and on one thread), full drops per second (one drop, and a batch of 1024), and the
speed-up of one full drop over the scipy reference of the same model
(``vrd_gym.physics.reference``). Every figure is the best of ``--repeats`` timings, so
background load shows up as little as possible.
Targets: a full drop at least 1000x faster than the scipy reference; N = 1024 at or below
10 ns per lander-substep.

The planar (3 d.o.f.) kernel is timed the same way, each of its figures interleaved with the
one-third kernel's in the same run so that their ratio is measured under the same load: ns per
lander-substep at N = 1 and N = 1024 (target: at most 4 times the one-third kernel's, with and
without friction), and one planar landing (1 s at the planar default step) against its scipy
reference (``vrd_gym.physics.planar_reference``; target: at least 500 times faster).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from vrd_gym.params import LanderParams
from vrd_gym.params_planar import PlanarLanderParams
from vrd_gym.physics.planar_reference import reference_landing
from vrd_gym.physics.reference import reference_drop
from vrd_gym.physics.threads import Stepper, available_threads
from vrd_gym.simulation import DEFAULT_DURATION_S, DEFAULT_SIM_DT, LanderBatch, simulate_drop
from vrd_gym.simulation_planar import (
    DEFAULT_PLANAR_SIM_DT,
    PlanarLanderBatch,
    simulate_planar_landing,
)


def best_time(fn, repeats: int) -> float:
    """The shortest of `repeats` timings of `fn()` [s]: background load shows up least."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def kernel_ns_per_lander_substep(n: int, substeps: int, repeats: int, spring: str = "vrd",
                                 parallel: bool | None = None) -> float:
    batch = LanderBatch([LanderParams(spring_model=spring)] * n)
    batch.stepper = Stepper(parallel=parallel)
    damping = np.full(n, 0.01)
    ratchet = np.zeros(n, dtype=bool)
    batch.step(damping, ratchet, 10)  # compile / warm up
    sec = best_time(lambda: batch.step(damping, ratchet, substeps), repeats)
    return sec / (n * substeps) * 1e9


def planar_against_one_third(n: int, substeps: int, repeats: int, spring: str = "vrd",
                             friction: float = 0.0) -> tuple[float, float]:
    """ns per lander-substep of the planar and of the one-third kernel, timed in turn (best of
    ``repeats`` each) on the same landing, so that a slow spell of the machine hits both."""
    leg = LanderParams(spring_model=spring, ground_friction=friction)
    third = LanderBatch([leg] * n)
    planar = PlanarLanderBatch([PlanarLanderParams(leg=leg)] * n)
    d1, r1 = np.full(n, 0.01), np.zeros(n, dtype=bool)
    d2, r2 = np.full((n, 2), 0.01), np.zeros((n, 2), dtype=bool)
    third.step(d1, r1, 10)  # compile / warm up
    planar.step(d2, r2, 10)
    t_third, t_planar = [], []
    for _ in range(repeats):
        t_third.append(best_time(lambda: third.step(d1, r1, substeps), 1))
        t_planar.append(best_time(lambda: planar.step(d2, r2, substeps), 1))
    scale = 1e9 / (n * substeps)
    return min(t_planar) * scale, min(t_third) * scale


def planar(repeats: int = 5) -> dict:
    """The planar kernel's figures (see the module docstring)."""
    out: dict = {"planar_sim_dt": DEFAULT_PLANAR_SIM_DT}
    for spring, friction in (("vrd", 0.0), ("linear", 0.0), ("vrd", 0.3)):
        for n, substeps in ((1, 50_000), (1024, 1_000)):
            key = f"planar_{spring}_mu{friction:g}_N{n}"
            ns, ns_third = planar_against_one_third(n, substeps, repeats, spring, friction)
            out[f"{key}_ns_per_lander_substep"] = ns
            out[f"{key}_one_third_ns_per_lander_substep"] = ns_third
            out[f"{key}_ratio_to_one_third"] = ns / ns_third
    params = PlanarLanderParams()
    simulate_planar_landing(params, duration_s=0.01, record_every=None)  # warm
    t_landing = best_time(lambda: simulate_planar_landing(params, record_every=None), repeats)
    t_ref = best_time(lambda: reference_landing(params, duration_s=DEFAULT_DURATION_S), 1)
    out["planar_substeps_per_landing"] = int(round(DEFAULT_DURATION_S / DEFAULT_PLANAR_SIM_DT))
    out["planar_landing_s"] = t_landing
    out["planar_reference_landing_s"] = t_ref
    out["planar_speedup_vs_reference"] = t_ref / t_landing
    return out


def run(repeats: int = 5, with_planar: bool = True) -> dict:
    params = LanderParams()
    simulate_drop(params, duration_s=0.01, record_every=None)  # warm the compile cache
    n_drop = int(round(DEFAULT_DURATION_S / DEFAULT_SIM_DT))
    out: dict = {
        "sim_dt": DEFAULT_SIM_DT,
        "duration_s": DEFAULT_DURATION_S,
        "substeps_per_drop": n_drop,
        "threads": available_threads(),
        "cpu_count": os.cpu_count(),
    }
    for spring in ("vrd", "linear"):
        for n, substeps in ((1, 200_000), (1024, 2_000)):
            ns = kernel_ns_per_lander_substep(n, substeps, repeats, spring)
            out[f"{spring}_N{n}_ns_per_lander_substep"] = ns
            out[f"{spring}_N{n}_substeps_per_s"] = 1e9 / ns
    out["vrd_N1024_one_thread_ns_per_lander_substep"] = kernel_ns_per_lander_substep(
        1024, 2_000, repeats, "vrd", parallel=False)
    t_drop = best_time(lambda: simulate_drop(params, record_every=None), repeats)
    out["drop_s"] = t_drop
    out["drops_per_s"] = 1.0 / t_drop

    batch_params = [params] * 1024

    def batch_drop():
        b = LanderBatch(batch_params)
        b.step(np.full(1024, params.effective_hinge_damping), np.zeros(1024, bool), n_drop)

    t_batch = best_time(batch_drop, max(1, repeats // 2))
    out["batched_drops_per_s"] = 1024 / t_batch
    t_ref = best_time(lambda: reference_drop(params, duration_s=DEFAULT_DURATION_S), 1)
    out["reference_drop_s"] = t_ref
    out["speedup_vs_reference"] = t_ref / t_drop
    if with_planar:
        out.update(planar(repeats))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    res = run(args.repeats)
    if args.json:
        print(json.dumps(res))
        return 0
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    table = Table(title=f"physics kernel (sim_dt = {res['sim_dt']:g} s, "
                        f"{res['threads']} threads on {res['cpu_count']} CPUs)")
    table.add_column("measure")
    table.add_column("value", justify="right")
    for spring in ("vrd", "linear"):
        for n in (1, 1024):
            table.add_row(f"{spring}, N = {n}: ns per lander-substep",
                          f"{res[f'{spring}_N{n}_ns_per_lander_substep']:.1f}")
            table.add_row(f"{spring}, N = {n}: lander-substeps per second",
                          f"{res[f'{spring}_N{n}_substeps_per_s']:.3g}")
    table.add_row("vrd, N = 1024, one thread: ns per lander-substep",
                  f"{res['vrd_N1024_one_thread_ns_per_lander_substep']:.1f}")
    table.add_row(f"full drop ({res['substeps_per_drop']} substeps): drops per second",
                  f"{res['drops_per_s']:.0f}")
    table.add_row("batch of 1024 drops: drops per second", f"{res['batched_drops_per_s']:.0f}")
    table.add_row(r"scipy reference drop \[s]", f"{res['reference_drop_s']:.2f}")  # (rich markup)
    table.add_row("full drop speed-up over the scipy reference",
                  f"{res['speedup_vs_reference']:.0f}x")
    for spring, friction in (("vrd", 0.0), ("linear", 0.0), ("vrd", 0.3)):
        for n in (1, 1024):
            key = f"planar_{spring}_mu{friction:g}_N{n}"
            table.add_row(f"planar {spring}, mu = {friction:g}, N = {n}: ns per lander-substep "
                          "(one-third, ratio)",
                          f"{res[key + '_ns_per_lander_substep']:.1f} "
                          f"({res[key + '_one_third_ns_per_lander_substep']:.1f}, "
                          f"{res[key + '_ratio_to_one_third']:.2f}x)")
    table.add_row(f"planar landing ({res['planar_substeps_per_landing']} substeps) [s]",
                  f"{res['planar_landing_s']:.4f}")
    table.add_row("scipy reference planar landing [s]", f"{res['planar_reference_landing_s']:.2f}")
    table.add_row("planar landing speed-up over the scipy reference",
                  f"{res['planar_speedup_vs_reference']:.0f}x")
    Console(width=170).print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

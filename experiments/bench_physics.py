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
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from vrd_gym.params import LanderParams
from vrd_gym.physics.reference import reference_drop
from vrd_gym.physics.threads import Stepper, available_threads
from vrd_gym.simulation import DEFAULT_DURATION_S, DEFAULT_SIM_DT, LanderBatch, simulate_drop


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


def run(repeats: int = 5) -> dict:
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
    Console(width=170).print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

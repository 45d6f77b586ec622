"""Speed of the physics kernel, measured in one run against a reference measured in the same run.

    python -m experiments.bench_physics [--repeats 5] [--json] [--quick]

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
reference (``vrd_gym.physics.planar_reference`` at rtol 1e-10; target: at least 500 times
faster). Both sides of that comparison are timed on a prepared landing: the kernel's substeps of
one lander already at touchdown (its batch built, the touchdown found and the code compiled
before the clock starts), the reference's solver alone (``metrics=False``), each the best of
its timings (the reference's of at most 3).

``--quick`` runs every measurement on a small scale (N = 1 and N = 64, short landings, one
repeat) in a few seconds: a smoke run of the script, whose figures are not the benchmark's.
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


#: The full benchmark's sizes and lengths, and the quick smoke run's.
FULL = {"big_n": 1024, "third_substeps": (200_000, 2_000), "planar_substeps": (50_000, 1_000),
        "duration_s": DEFAULT_DURATION_S}
QUICK = {"big_n": 64, "third_substeps": (2_000, 200), "planar_substeps": (1_000, 50),
         "duration_s": 0.02}


def planar_landing_against_reference(duration_s: float, repeats: int,
                                     params: PlanarLanderParams | None = None) -> dict:
    """One planar landing of ``duration_s`` at the planar default step, the kernel's substeps of
    a prepared lander (built at its touchdown, compiled) against the scipy reference's solver
    (rtol 1e-10, without the metrics' post-processing)."""
    params = PlanarLanderParams() if params is None else params
    n_sub = int(round(duration_s / DEFAULT_PLANAR_SIM_DT))
    damping = np.full((1, 2), params.leg.effective_hinge_damping)
    ratchet = np.zeros((1, 2), dtype=bool)
    PlanarLanderBatch([params]).step(damping, ratchet, 10)  # compile / warm up
    batches = [PlanarLanderBatch([params]) for _ in range(repeats)]  # set-up off the clock
    times = []
    for batch in batches:
        t0 = time.perf_counter()
        batch.step(damping, ratchet, n_sub)
        times.append(time.perf_counter() - t0)
    reference_landing(params, duration_s=min(duration_s, 1e-3), metrics=False)  # warm
    # the best of (up to 3) timings, as the kernel's, so that load does not flatter the ratio
    t_ref = best_time(lambda: reference_landing(params, duration_s=duration_s, rtol=1e-10,
                                                metrics=False), min(repeats, 3))
    return {"planar_substeps_per_landing": n_sub, "planar_landing_s": min(times),
            "planar_reference_landing_s": t_ref, "planar_speedup_vs_reference": t_ref / min(times)}


def planar(repeats: int = 5, scale: dict = FULL) -> dict:
    """The planar kernel's figures (see the module docstring)."""
    out: dict = {"planar_sim_dt": DEFAULT_PLANAR_SIM_DT}
    sizes = (1, scale["big_n"])
    for spring, friction in PLANAR_CASES:
        for n, substeps in zip(sizes, scale["planar_substeps"], strict=True):
            key = f"planar_{spring}_mu{friction:g}_N{n}"
            ns, ns_third = planar_against_one_third(n, substeps, repeats, spring, friction)
            out[f"{key}_ns_per_lander_substep"] = ns
            out[f"{key}_one_third_ns_per_lander_substep"] = ns_third
            out[f"{key}_ratio_to_one_third"] = ns / ns_third
    out.update(planar_landing_against_reference(scale["duration_s"], repeats))
    return out


#: The planar kernel's timed landings: (spring model, friction coefficient).
PLANAR_CASES = (("vrd", 0.0), ("linear", 0.0), ("vrd", 0.3))


def run(repeats: int = 5, with_planar: bool = True, quick: bool = False) -> dict:
    """Every figure of the benchmark (``quick``: the smoke run's small scale, one repeat)."""
    scale = QUICK if quick else FULL
    repeats = 1 if quick else repeats
    duration = scale["duration_s"]
    params = LanderParams()
    simulate_drop(params, duration_s=0.01, record_every=None)  # warm the compile cache
    n_drop = int(round(duration / DEFAULT_SIM_DT))
    big = scale["big_n"]
    out: dict = {
        "quick": quick,
        "sizes": [1, big],
        "sim_dt": DEFAULT_SIM_DT,
        "duration_s": duration,
        "substeps_per_drop": n_drop,
        "threads": available_threads(),
        "cpu_count": os.cpu_count(),
    }
    for spring in ("vrd", "linear"):
        for n, substeps in zip((1, big), scale["third_substeps"], strict=True):
            ns = kernel_ns_per_lander_substep(n, substeps, repeats, spring)
            out[f"{spring}_N{n}_ns_per_lander_substep"] = ns
            out[f"{spring}_N{n}_substeps_per_s"] = 1e9 / ns
    out[f"vrd_N{big}_one_thread_ns_per_lander_substep"] = kernel_ns_per_lander_substep(
        big, scale["third_substeps"][1], repeats, "vrd", parallel=False)
    t_drop = best_time(lambda: simulate_drop(params, duration_s=duration, record_every=None),
                       repeats)
    out["drop_s"] = t_drop
    out["drops_per_s"] = 1.0 / t_drop

    batch_params = [params] * big

    def batch_drop():
        b = LanderBatch(batch_params)
        b.step(np.full(big, params.effective_hinge_damping), np.zeros(big, bool), n_drop)

    t_batch = best_time(batch_drop, max(1, repeats // 2))
    out["batched_drops_per_s"] = big / t_batch
    t_ref = best_time(lambda: reference_drop(params, duration_s=duration), 1)
    out["reference_drop_s"] = t_ref
    out["speedup_vs_reference"] = t_ref / t_drop
    if with_planar:
        out.update(planar(repeats, scale))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--quick", action="store_true",
                        help="a smoke run on a small scale (a few seconds; not the benchmark)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats = {args.repeats} is outside its valid range [1, inf)")
    res = run(args.repeats, quick=args.quick)
    if args.json:
        print(json.dumps(res))
        return 0
    _print(res)
    return 0


def _print(res: dict) -> None:
    """The table of :func:`run`'s figures."""
    from rich.console import Console  # noqa: PLC0415
    from rich.table import Table  # noqa: PLC0415

    table = Table(title=f"physics kernel (sim_dt = {res['sim_dt']:g} s, "
                        f"{res['threads']} threads on {res['cpu_count']} CPUs"
                        + (", --quick: a smoke run, not the benchmark)" if res["quick"] else ")"))
    table.add_column("measure")
    table.add_column("value", justify="right")
    big = res["sizes"][1]
    for spring in ("vrd", "linear"):
        for n in res["sizes"]:
            table.add_row(f"{spring}, N = {n}: ns per lander-substep",
                          f"{res[f'{spring}_N{n}_ns_per_lander_substep']:.1f}")
            table.add_row(f"{spring}, N = {n}: lander-substeps per second",
                          f"{res[f'{spring}_N{n}_substeps_per_s']:.3g}")
    table.add_row(f"vrd, N = {big}, one thread: ns per lander-substep",
                  f"{res[f'vrd_N{big}_one_thread_ns_per_lander_substep']:.1f}")
    table.add_row(f"full drop ({res['substeps_per_drop']} substeps): drops per second",
                  f"{res['drops_per_s']:.0f}")
    table.add_row(f"batch of {big} drops: drops per second", f"{res['batched_drops_per_s']:.0f}")
    table.add_row(r"scipy reference drop \[s]", f"{res['reference_drop_s']:.2f}")  # (rich markup)
    table.add_row("full drop speed-up over the scipy reference",
                  f"{res['speedup_vs_reference']:.0f}x")
    for spring, friction in PLANAR_CASES:
        for n in res["sizes"]:
            key = f"planar_{spring}_mu{friction:g}_N{n}"
            table.add_row(f"planar {spring}, mu = {friction:g}, N = {n}: ns per lander-substep "
                          "(one-third, ratio)",
                          f"{res[key + '_ns_per_lander_substep']:.1f} "
                          f"({res[key + '_one_third_ns_per_lander_substep']:.1f}, "
                          f"{res[key + '_ratio_to_one_third']:.2f}x)")
    table.add_row(f"planar landing ({res['planar_substeps_per_landing']} substeps) \\[s]",
                  f"{res['planar_landing_s']:.4f}")
    table.add_row(r"scipy reference planar landing (rtol 1e-10, solver alone) \[s]",
                  f"{res['planar_reference_landing_s']:.2f}")
    table.add_row("planar landing speed-up over the scipy reference",
                  f"{res['planar_speedup_vs_reference']:.0f}x")
    Console(width=170).print(table)


if __name__ == "__main__":
    raise SystemExit(main())

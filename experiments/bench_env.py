"""Speed of the environments, measured side by side with CartPole in the same run.

    python -m experiments.bench_env [--steps 100000] [--repeats 5] [--json]

1. ``vrd_gym/VRDLander-v0`` against ``CartPole-v1``, both made with ``gymnasium.make`` (so both
   carry the same wrappers), random actions sampled beforehand, resets included in the timing.
   The lander runs at ``sim_dt = 1e-4`` s (ten physics substeps per 1 ms step, the target's
   setting) and at the default ``sim_dt`` (the core's 5e-5 s: twenty substeps).
2. The native ``VRDLanderVectorEnv`` against ``CartPoleVectorEnv`` (both through
   ``gymnasium.make_vec`` with ``vectorization_mode="vector_entry_point"``) at N = 16, 256 and
   1024, serial and multi-threaded, ten substeps per step, timed twice: over the first steps
   after reset (no lander's episode has ended yet) and in the steady state after
   ``STEADY_WARMUP_STEPS`` steps, where episodes end, their infos are built and the
   sub-environments reset (CartPole's episodes, about 20 random steps, end all the time in both).
3. ``import vrd_gym`` + ``gymnasium.make`` + ``reset`` + the first ``step`` in a fresh process
   with a warm compile cache (the first child process warms it).

Ratios are the lander's steps per second over CartPole's (> 1: the lander is faster). Every
figure is the best of ``--repeats`` timings, so that background load shows up as little as
possible. Targets: single ratio >= 1.0 at ten substeps; vector ratio >= 0.5 at N = 1024 (both
timings are printed); first step < 1 s.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import gymnasium as gym
import numba

import vrd_gym
from vrd_gym import ENV_ID

from experiments.bench_physics import best_time

TEN_SUBSTEPS_SIM_DT = 1e-4  # with the default ctrl_dt of 1 ms
#: Steps from reset before the steady-state timing: the landers' episodes (a few hundred steps
#: with random actions) have ended and restarted, so resets and episode infos are in the mix.
STEADY_WARMUP_STEPS = 1500



def single_steps_per_s(env_id: str, steps: int, repeats: int, **kwargs) -> tuple[float, int]:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    episodes = 0

    def loop() -> None:
        nonlocal episodes
        episodes = 0
        step, reset = env.step, env.reset
        for a in actions:
            _, _, term, trunc, _ = step(a)
            if term or trunc:
                reset()
                episodes += 1

    loop()  # warm-up: compile caches, first-step checks of the wrappers
    sec = best_time(loop, repeats)
    env.close()
    return steps / sec, episodes


def vector_steps_per_s(env_id: str, n: int, calls: int, repeats: int, warmup: int,
                       **kwargs) -> float:
    """Sub-environment steps per second of ``calls`` steps after ``warmup`` steps from reset."""
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(calls)]

    def loop() -> None:
        step = envs.step
        for a in actions:
            step(a)

    for k in range(warmup):
        envs.step(actions[k % calls])
    loop()
    sec = best_time(loop, repeats)
    envs.close()
    return n * calls / sec


_FIRST_STEP = """
import time
t0 = time.perf_counter()
import gymnasium as gym
import vrd_gym
env = gym.make("vrd_gym/VRDLander-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
print(time.perf_counter() - t0)
"""


def first_step_seconds(tries: int = 3) -> tuple[float, float]:
    """(in-process seconds from before the imports, wall seconds of the whole process)."""
    subprocess.run([sys.executable, "-c", _FIRST_STEP], check=True, capture_output=True)
    inner, wall = [], []
    for _ in range(tries):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _FIRST_STEP], check=True,
                             capture_output=True, text=True)
        wall.append(time.perf_counter() - t0)
        inner.append(float(out.stdout.strip().splitlines()[-1]))
    return min(inner), min(wall)


def run(steps: int = 100_000, repeats: int = 5, sizes: tuple[int, ...] = (16, 256, 1024),
        steady_warmup: int = STEADY_WARMUP_STEPS, first_step_tries: int = 3) -> dict:
    out: dict = {
        "gymnasium": gym.__version__,
        "vrd_gym": vrd_gym.__version__,
        "numba_threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "steps": steps,
    }
    cart, cart_eps = single_steps_per_s("CartPole-v1", steps, repeats)
    ten, ten_eps = single_steps_per_s(ENV_ID, steps, repeats, sim_dt=TEN_SUBSTEPS_SIM_DT)
    default, _ = single_steps_per_s(ENV_ID, steps, repeats)
    out["single"] = {
        "cartpole_steps_per_s": cart,
        "cartpole_episodes": cart_eps,
        "vrd_10_substeps_steps_per_s": ten,
        "vrd_10_substeps_episodes": ten_eps,
        "vrd_default_substeps_steps_per_s": default,
        "ratio_10_substeps": ten / cart,
        "ratio_default_substeps": default / cart,
    }
    out["steady_warmup_steps"] = steady_warmup
    vec = {}
    for n in sizes:
        calls = max(100, 32_000 // n)
        row: dict = {}
        for label, warmup in (("", 0), ("steady_", steady_warmup)):
            c = vector_steps_per_s("CartPole-v1", n, calls, repeats, warmup)
            s = vector_steps_per_s(ENV_ID, n, calls, repeats, warmup,
                                   sim_dt=TEN_SUBSTEPS_SIM_DT, parallel=False)
            p = vector_steps_per_s(ENV_ID, n, calls, repeats, warmup,
                                   sim_dt=TEN_SUBSTEPS_SIM_DT, parallel=True)
            row.update({
                f"{label}cartpole_steps_per_s": c,
                f"{label}vrd_serial_steps_per_s": s,
                f"{label}vrd_parallel_steps_per_s": p,
                f"{label}ratio_serial": s / c,
                f"{label}ratio_parallel": p / c,
                f"{label}ratio_best": max(s, p) / c,
            })
        vec[str(n)] = row
    out["vector"] = vec
    inner, wall = first_step_seconds(first_step_tries)
    out["first_step_s"] = inner
    out["first_step_process_wall_s"] = wall
    return out


def _print(res: dict) -> None:
    s = res["single"]
    print(f"vrd-gym {res['vrd_gym']}, gymnasium {res['gymnasium']}, "
          f"{res['numba_threads']} numba threads on {res['cpu_count']} CPUs")
    print(f"\nsingle env through gymnasium.make, {res['steps']} random steps, resets included")
    print(f"  CartPole-v1                         {s['cartpole_steps_per_s']:>12,.0f} steps/s")
    print(f"  VRDLander-v0, 10 substeps per step  {s['vrd_10_substeps_steps_per_s']:>12,.0f} "
          f"steps/s   ratio {s['ratio_10_substeps']:.2f}")
    print(f"  VRDLander-v0, default (20 substeps) {s['vrd_default_substeps_steps_per_s']:>12,.0f} "
          f"steps/s   ratio {s['ratio_default_substeps']:.2f}")
    print("\nvector env (vector_entry_point), sub-environment steps per second, 10 substeps")
    for label, title in (("", "the first steps after reset (no episode has ended yet)"),
                         ("steady_", f"steady state, after {res['steady_warmup_steps']} steps "
                                     "(episodes ending and resetting)")):
        print(f"  {title}")
        print(f"  {'N':>5} {'CartPoleVectorEnv':>18} {'VRD serial':>12} {'VRD threads':>12}"
              f" {'ratio serial':>13} {'ratio threads':>14}")
        for n, v in res["vector"].items():
            print(f"  {n:>5} {v[label + 'cartpole_steps_per_s']:>18,.0f}"
                  f" {v[label + 'vrd_serial_steps_per_s']:>12,.0f}"
                  f" {v[label + 'vrd_parallel_steps_per_s']:>12,.0f}"
                  f" {v[label + 'ratio_serial']:>13.2f} {v[label + 'ratio_parallel']:>14.2f}")
    print(f"\nimport + make + reset + first step, fresh process, warm cache: "
          f"{res['first_step_s']:.2f} s (whole process {res['first_step_process_wall_s']:.2f} s)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="single-env steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings per figure (best kept)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    res = run(args.steps, args.repeats)
    if args.json:
        print(json.dumps(res))
    else:
        _print(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

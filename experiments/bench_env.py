"""Speed of the environments, measured side by side with CartPole in the same run.

    python -m experiments.bench_env [--steps 100000] [--repeats 5] [--json]

1. ``vrd_gym/VRDLander-v0`` against ``CartPole-v1``, both made with ``gymnasium.make`` (so both
   carry the same wrappers), random actions sampled beforehand, resets included in the timing.
   The lander runs at ``sim_dt = 1e-4`` s (ten physics substeps per 1 ms step, the target's
   setting) and at the default ``sim_dt`` (the core's 5e-5 s: twenty substeps).
2. The native ``VRDLanderVectorEnv`` against ``CartPoleVectorEnv`` (both through
   ``gymnasium.make_vec`` with ``vectorization_mode="vector_entry_point"``) at N = 16, 256 and
   1024, ten substeps per step, with the env's three ways of stepping: ``serial``
   (``parallel=False``), ``threads`` (``parallel=True``) and ``default`` (``parallel=None``:
   from 128 landers on, whichever of the two is faster at the time). Timed twice: from reset (a
   warm-up pass, then the timed passes of ``max(100, 32000 // N)`` steps; the landers' first
   episodes end after about 350 steps, so at N = 1024 the first two passes see none end) and in
   the steady state after ``STEADY_WARMUP_STEPS`` steps, where episodes end, their infos are
   built and the sub-environments reset (CartPole's episodes, about 20 random steps, end all
   the time in both).
3. The same at the largest N with a busy process (a Python loop the benchmark starts and stops
   itself) taking one core: the machine under load.
4. ``vrd_gym/VRDPlanarLander-v0`` (the planar lander, its defaults: 50 substeps of the planar
   core per 1 ms step, sensor noise and actuator lags on) against ``CartPole-v1`` (single,
   ``--planar-steps`` random steps) and its native vector env against ``CartPoleVectorEnv`` at
   N = 1024 (``max(100, 32000 // N)`` steps from reset), timed in turn in the same run.
   ``--planar-only`` runs this part alone.
5. ``import vrd_gym`` + ``gymnasium.make`` + ``reset`` + the first ``step`` in a fresh process
   with a warm compile cache (the first child process warms it); with ``--cold``, also with an
   empty compile cache, and the first ``make_vec`` step after it.
6. ``render()`` in ``render_mode="rgb_array"``: the seconds per frame against one step of the
   same environment (ten substeps), both timed on the same landing, frame after step.

Ratios are the lander's steps per second over CartPole's (> 1: the lander is faster). Every
figure is the best of ``--repeats`` timings, so that background load shows up as little as
possible, and the timings of the environments compared are taken in turn (CartPole, the lander
serial, threaded, default, CartPole, ...), so that a slow spell of the machine hits all alike.
Targets: single ratio >= 1.0 at ten substeps; vector ratio >= 0.5 at N = 1024 (every timing is
printed); first step < 1 s; under load the default no slower than serial; a frame well under
10 ms (a 50 fps window's budget per frame is 20 ms).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np

import vrd_gym
from vrd_gym import ENV_ID, PLANAR_ENV_ID
from vrd_gym.physics.threads import available_threads

TEN_SUBSTEPS_SIM_DT = 1e-4  # with the default ctrl_dt of 1 ms
#: Steps from reset before the steady-state timing: the landers' episodes (a few hundred steps
#: with random actions) have ended and restarted, so resets and episode infos are in the mix.
STEADY_WARMUP_STEPS = 1500
#: The lander's ways of stepping a vector env: name -> its ``parallel`` argument.
STEPPING = {"serial": False, "threads": True, "default": None}
#: Frames rendered per timing pass (each after a step of the same landing).
RENDER_FRAMES = 300
_COLUMN = {"serial": "serial", "threads": "parallel", "default": "default"}  # result key names


class _Timed:
    """One environment with its actions sampled beforehand; ``once()`` times one pass over them."""

    def __init__(self, env, calls: int, n: int, resets: bool):
        self.env = env
        self.n = n  # sub-environments per step (1 for a single env)
        self.resets = resets  # a single env resets itself at an episode's end
        env.reset(seed=0)
        env.action_space.seed(0)
        self.actions = [env.action_space.sample() for _ in range(calls)]
        self.episodes = 0

    def run(self, steps: int | None = None) -> None:
        step, reset = self.env.step, self.env.reset
        actions = self.actions if steps is None else [
            self.actions[k % len(self.actions)] for k in range(steps)]
        episodes = 0
        for a in actions:
            _, _, term, trunc, _ = step(a)
            if self.resets and (term or trunc):
                reset()
                episodes += 1
        self.episodes = episodes

    def once(self) -> float:
        t0 = time.perf_counter()
        self.run()
        return time.perf_counter() - t0

    def steps_per_s(self, seconds: float) -> float:
        return self.n * len(self.actions) / seconds


def interleaved_best(timed: list[_Timed], repeats: int) -> list[float]:
    """The shortest of ``repeats`` passes of each environment [s], the passes taken in turn
    (A, B, C, A, B, C, ...) so that a slow spell of the machine hits every one alike."""
    best = [math.inf] * len(timed)
    for _ in range(repeats):
        for k, t in enumerate(timed):
            best[k] = min(best[k], t.once())
    return best


def single_timed(env_id: str, steps: int, **kwargs) -> _Timed:
    t = _Timed(gym.make(env_id, **kwargs), steps, 1, resets=True)
    t.run()  # warm-up: compile caches, first-step checks of the wrappers
    return t


def vector_timed(env_id: str, n: int, calls: int, warmup: int, **kwargs) -> _Timed:
    """``calls`` steps of ``n`` sub-environments per pass, after ``warmup`` steps from reset."""
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    t = _Timed(envs, calls, n, resets=False)
    if warmup:
        t.run(warmup)
    t.run()  # warm-up pass
    return t


@contextlib.contextmanager
def busy_process():
    """A Python process spinning on one core while the block runs (started and stopped here)."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)  # let it take its core
        yield
    finally:
        proc.kill()
        proc.wait()


_FIRST_STEP = """
import time
t0 = time.perf_counter()
import gymnasium as gym
import vrd_gym
env = gym.make("vrd_gym/VRDLander-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
t1 = time.perf_counter()
envs = gym.make_vec("vrd_gym/VRDLander-v0", num_envs=256, vectorization_mode="vector_entry_point")
envs.reset(seed=0)
envs.step(envs.action_space.sample())
print(t1 - t0, time.perf_counter() - t1)
"""


def first_step_seconds(tries: int = 3) -> tuple[float, float, float]:
    """(in-process seconds from before the imports to the first step, wall seconds of the
    whole process, seconds of the first ``make_vec`` step after it), the best of ``tries``
    with a warm compile cache (the first child process warms it)."""
    subprocess.run([sys.executable, "-c", _FIRST_STEP], check=True, capture_output=True)
    inner, wall, vec = [], [], []
    for _ in range(tries):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _FIRST_STEP], check=True,
                             capture_output=True, text=True)
        wall.append(time.perf_counter() - t0)
        first, vector = out.stdout.strip().splitlines()[-1].split()
        inner.append(float(first))
        vec.append(float(vector))
    return min(inner), min(wall), min(vec)


def cold_first_step_seconds() -> tuple[float, float]:
    """(import + make + reset + first step, then the first ``make_vec`` step) [s] in a fresh
    process with an empty compile cache: everything compiled on the way."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", _FIRST_STEP], check=True,
                             capture_output=True, text=True, env=env)
    first, vector = out.stdout.strip().splitlines()[-1].split()
    return float(first), float(vector)


def render_seconds(frames: int = RENDER_FRAMES, repeats: int = 5) -> dict:
    """Seconds per ``rgb_array`` frame and per step of the same environment (ten substeps),
    timed alternately on the same landings (step, frame, step, frame, ...): the best of
    ``repeats`` passes of ``frames`` each."""
    env = gym.make(ENV_ID, render_mode="rgb_array", sim_dt=TEN_SUBSTEPS_SIM_DT)
    env.reset(seed=0)
    env.render()  # the first frame allocates the canvas
    action = np.array([0.3, 1.0], np.float32)
    best_step = best_frame = math.inf
    for _ in range(repeats):
        env.reset(seed=0)
        step_s = frame_s = 0.0
        for _ in range(frames):
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(action)
            t1 = time.perf_counter()
            env.render()
            frame_s += time.perf_counter() - t1
            step_s += t1 - t0
            if term or trunc:
                env.reset()
        best_step, best_frame = min(best_step, step_s / frames), min(best_frame, frame_s / frames)
    env.close()
    return {"frames": frames, "frame_s": best_frame, "step_s": best_step,
            "frame_over_step": best_frame / best_step}


def vector_rows(n: int, repeats: int, steady_warmup: int) -> dict:
    """The vector timings at ``n`` landers: CartPole and each way of stepping, both windows."""
    calls = max(100, 32_000 // n)
    row: dict = {}
    for label, warmup in (("", 0), ("steady_", steady_warmup)):
        timed = [vector_timed("CartPole-v1", n, calls, warmup)] + [
            vector_timed(ENV_ID, n, calls, warmup, sim_dt=TEN_SUBSTEPS_SIM_DT, parallel=parallel)
            for parallel in STEPPING.values()
        ]
        speeds = [t.steps_per_s(sec)
                  for t, sec in zip(timed, interleaved_best(timed, repeats), strict=True)]
        for t in timed:
            t.env.close()
        cart = speeds[0]
        row[f"{label}cartpole_steps_per_s"] = cart
        for name, speed in zip(STEPPING, speeds[1:], strict=True):
            row[f"{label}vrd_{_COLUMN[name]}_steps_per_s"] = speed
            row[f"{label}ratio_{_COLUMN[name]}"] = speed / cart
        row[f"{label}ratio_best"] = max(speeds[1:]) / cart
    return row


def planar_rows(steps: int, repeats: int, n: int = 1024) -> dict:
    """The planar lander against CartPole: single envs, and vector envs at ``n``."""
    single = [single_timed("CartPole-v1", steps), single_timed(PLANAR_ENV_ID, steps)]
    cart, planar = (t.steps_per_s(sec) for t, sec in zip(single, interleaved_best(single, repeats),
                                                                  strict=True))
    for t in single:
        t.env.close()
    calls = max(100, 32000 // n)
    vector = [vector_timed("CartPole-v1", n, calls, 0), vector_timed(PLANAR_ENV_ID, n, calls, 0)]
    vcart, vplanar = (t.steps_per_s(sec) for t, sec in zip(vector, interleaved_best(vector,
                                                                                  repeats),
                                                                  strict=True))
    for t in vector:
        t.env.close()
    return {"steps": steps, "cartpole_steps_per_s": cart, "planar_steps_per_s": planar,
            "ratio": planar / cart, "n": n, "vector_cartpole_steps_per_s": vcart,
            "vector_planar_steps_per_s": vplanar, "vector_ratio": vplanar / vcart}


def _print_planar(r: dict) -> None:
    print(f"\nplanar lander (VRDPlanarLander-v0, defaults: 50 substeps per step), "
          f"{r['steps']} random single-env steps; vector at N = {r['n']}")
    print(f"  CartPole-v1              {r['cartpole_steps_per_s']:>12,.0f} steps/s")
    print(f"  VRDPlanarLander-v0       {r['planar_steps_per_s']:>12,.0f} steps/s   "
          f"ratio {r['ratio']:.3f}")
    print(f"  CartPoleVectorEnv        {r['vector_cartpole_steps_per_s']:>12,.0f} "
          "sub-env steps/s")
    print(f"  VRDPlanarLanderVectorEnv {r['vector_planar_steps_per_s']:>12,.0f} "
          f"sub-env steps/s   ratio {r['vector_ratio']:.3f}")


def run(steps: int = 100_000, repeats: int = 5, sizes: tuple[int, ...] = (16, 256, 1024),
        steady_warmup: int = STEADY_WARMUP_STEPS, first_step_tries: int = 3,
        loaded_sizes: tuple[int, ...] | None = None, cold: bool = False,
        planar_steps: int = 20_000, render_frames: int = RENDER_FRAMES) -> dict:
    out: dict = {
        "gymnasium": gym.__version__,
        "vrd_gym": vrd_gym.__version__,
        "threads": available_threads(),
        "cpu_count": os.cpu_count(),
        "steps": steps,
    }
    single = [single_timed("CartPole-v1", steps),
              single_timed(ENV_ID, steps, sim_dt=TEN_SUBSTEPS_SIM_DT),
              single_timed(ENV_ID, steps)]
    cart, ten, default = (t.steps_per_s(sec) for t, sec in
                          zip(single, interleaved_best(single, repeats), strict=True))
    out["single"] = {
        "cartpole_steps_per_s": cart,
        "cartpole_episodes": single[0].episodes,
        "vrd_10_substeps_steps_per_s": ten,
        "vrd_10_substeps_episodes": single[1].episodes,
        "vrd_default_substeps_steps_per_s": default,
        "ratio_10_substeps": ten / cart,
        "ratio_default_substeps": default / cart,
    }
    for t in single:
        t.env.close()
    out["render"] = render_seconds(render_frames, repeats)
    out["steady_warmup_steps"] = steady_warmup
    out["vector"] = {str(n): vector_rows(n, repeats, steady_warmup) for n in sizes}
    loaded = sizes[-1:] if loaded_sizes is None else loaded_sizes
    with busy_process():
        out["loaded"] = {str(n): vector_rows(n, repeats, steady_warmup) for n in loaded}
    out["planar"] = planar_rows(planar_steps, repeats)
    inner, wall, vec = first_step_seconds(first_step_tries)
    out["first_step_s"] = inner
    out["first_step_process_wall_s"] = wall
    out["first_make_vec_step_s"] = vec
    if cold:
        out["cold_first_step_s"], out["cold_first_make_vec_step_s"] = cold_first_step_seconds()
    return out


def _print_vector(rows: dict, label: str) -> None:
    print(f"  {'N':>5} {'CartPoleVectorEnv':>18}" + "".join(f" {'VRD ' + m:>12}" for m in STEPPING)
          + "".join(f" {'ratio ' + m:>14}" for m in STEPPING))
    for n, v in rows.items():
        print(f"  {n:>5} {v[label + 'cartpole_steps_per_s']:>18,.0f}"
              + "".join(f" {v[f'{label}vrd_{_COLUMN[m]}_steps_per_s']:>12,.0f}" for m in STEPPING)
              + "".join(f" {v[f'{label}ratio_{_COLUMN[m]}']:>14.2f}" for m in STEPPING))


def _print(res: dict) -> None:
    s = res["single"]
    print(f"vrd-gym {res['vrd_gym']}, gymnasium {res['gymnasium']}, "
          f"{res['threads']} threads on {res['cpu_count']} CPUs")
    print(f"\nsingle env through gymnasium.make, {res['steps']} random steps, resets included")
    print(f"  CartPole-v1                         {s['cartpole_steps_per_s']:>12,.0f} steps/s")
    print(f"  VRDLander-v0, 10 substeps per step  {s['vrd_10_substeps_steps_per_s']:>12,.0f} "
          f"steps/s   ratio {s['ratio_10_substeps']:.2f}")
    print(f"  VRDLander-v0, default (20 substeps) {s['vrd_default_substeps_steps_per_s']:>12,.0f} "
          f"steps/s   ratio {s['ratio_default_substeps']:.2f}")
    r = res["render"]
    print(f"\nrender_mode='rgb_array', {r['frames']} frames of a landing: "
          f"{r['frame_s'] * 1e3:.3f} ms per frame, {r['step_s'] * 1e3:.3f} ms per step "
          f"(10 substeps): a frame costs {r['frame_over_step']:.1f} steps")
    windows = (("", "from reset (the landers' first episodes end after ~350 steps)"),
               ("steady_", f"steady state, after {res['steady_warmup_steps']} steps "
                           "(episodes ending and resetting)"))
    for block, title in (("vector", "idle"), ("loaded", "with a busy process on one core")):
        print(f"\nvector env (vector_entry_point), {title}: sub-environment steps per second, "
              "10 substeps; ratio threads = parallel=True, default = parallel=None")
        for label, window in windows:
            print(f"  {window}")
            _print_vector(res[block], label)
    _print_planar(res["planar"])
    print(f"\nimport + make + reset + first step, fresh process, warm cache: "
          f"{res['first_step_s']:.2f} s (whole process {res['first_step_process_wall_s']:.2f} s);"
          f" then make_vec(256) + reset + first step: {res['first_make_vec_step_s']:.2f} s")
    if "cold_first_step_s" in res:
        print(f"the same with an empty compile cache: {res['cold_first_step_s']:.2f} s; then "
              f"make_vec(256) + reset + first step: {res['cold_first_make_vec_step_s']:.2f} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000, help="single-env steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings per figure (best kept)")
    parser.add_argument("--cold", action="store_true",
                        help="also time the first steps with an empty compile cache")
    parser.add_argument("--planar-steps", type=int, default=20_000,
                        help="single planar-env steps per timing")
    parser.add_argument("--planar-only", action="store_true",
                        help="time the planar lander against CartPole only")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.planar_only:
        res = planar_rows(args.planar_steps, args.repeats)
        print(json.dumps(res)) if args.json else _print_planar(res)
        return 0
    res = run(args.steps, args.repeats, cold=args.cold, planar_steps=args.planar_steps)
    if args.json:
        print(json.dumps(res))
    else:
        _print(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

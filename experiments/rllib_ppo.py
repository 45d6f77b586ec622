"""RLlib PPO on the VRD lander, the package's native vector environment under each env runner.

    python -m experiments.rllib_ppo                          # 10 iterations, a local Ray
    python -m experiments.rllib_ppo --iterations 200 --num-env-runners 4 --address auto
    python -m experiments.rllib_ppo --iterations 2 --checkpoint runs/rllib_ppo

Runs in an environment with RLlib (``pip install 'vrd-gym[rllib]'``, or ``make rllib``'s
``.venv-rllib``: RLlib pins its own Gymnasium). The lander is registered with RLlib by
:func:`vrd_gym.rllib.register`; each env runner steps ``--num-envs`` landers in one compiled
call (``gym_env_vectorize_mode="vector_entry_point"``). The agent decides every
``--ctrl-dt`` seconds (4 ms, as the shipped agents' frame skip of 4 control steps does) on the
default task (the Table 5 ranges, drops of 0.1-1 m). Each iteration prints the mean return of
the episodes that ended in it and the steps sampled so far.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from typing import Any


def build_config(*, num_envs: int = 16, num_env_runners: int = 0, train_batch: int = 4096,
                 minibatch: int = 512, epochs: int = 10, ctrl_dt: float = 0.004,
                 domain: str = "table5", seed: int = 0) -> Any:
    """The PPO configuration of the example (RLlib's new API stack)."""
    # RLlib is an optional dependency (the rllib extra)
    from ray.rllib.algorithms.ppo import PPOConfig  # noqa: PLC0415

    from vrd_gym.rllib import register  # noqa: PLC0415

    name = register()
    return (PPOConfig()
            .environment(name, env_config={"domain": domain, "drop_height": (0.1, 1.0),
                                           "ctrl_dt": ctrl_dt})
            .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=num_envs,
                         gym_env_vectorize_mode="vector_entry_point")
            .training(train_batch_size_per_learner=train_batch, minibatch_size=minibatch,
                      num_epochs=epochs, gamma=0.99, lr=3e-4)
            .debugging(seed=seed))


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.rllib_ppo",
                                description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--num-envs", type=int, default=16, help="landers per env runner")
    p.add_argument("--num-env-runners", type=int, default=0,
                   help="remote env runners (0: sample in this process)")
    p.add_argument("--train-batch", type=int, default=4096, help="steps per iteration")
    p.add_argument("--ctrl-dt", type=float, default=0.004, help="decision interval [s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--address", help="a running Ray cluster (default: a local Ray)")
    p.add_argument("--num-cpus", type=int, help="CPUs of a local Ray")
    p.add_argument("--checkpoint", metavar="DIR", help="save the trained algorithm here")
    args = p.parse_args(argv)
    for name in ("iterations", "num_envs", "train_batch"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')}: must be at least 1; got {getattr(args, name)}")
    try:
        import ray  # noqa: PLC0415 - the optional dependency
        import ray.rllib  # noqa: F401, PLC0415
    except ImportError as exc:
        p.error(f"needs RLlib (pip install 'vrd-gym[rllib]'): {exc}")

    from vrd_gym.benchmark.backend import init_ray  # noqa: PLC0415

    started = init_ray(args.address, num_cpus=args.num_cpus)
    algo = build_config(num_envs=args.num_envs, num_env_runners=args.num_env_runners,
                        train_batch=args.train_batch, minibatch=min(512, args.train_batch),
                        ctrl_dt=args.ctrl_dt, seed=args.seed).build_algo()
    t0 = time.perf_counter()
    for i in range(args.iterations):
        result = algo.train()
        runners = result["env_runners"]
        ret = runners.get("episode_return_mean")
        ret = math.nan if ret is None else float(ret)
        print(f"iteration {i + 1}: return {ret:.3f} (episodes ended this iteration: "
              f"{runners.get('num_episodes', 0)}), steps sampled "
              f"{int(runners.get('num_env_steps_sampled_lifetime', 0))}, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
    if args.checkpoint:
        print(f"saved {algo.save_to_path(args.checkpoint)}")
    algo.stop()
    if started is not None:  # (a Ray this process was connected to already stays)
        ray.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

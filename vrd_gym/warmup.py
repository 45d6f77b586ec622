"""Compile every compiled function the package runs, once, into numba's cache.

    python -m vrd_gym.warmup

numba compiles a function the first time a process calls it and keeps the machine code in its
cache (``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``); a later process loads it
instead of compiling again. With an empty cache the first landing, the first environment step
and the first vector-environment step each wait for their compiles (seconds, see the README);
``make install`` runs this module so that no user process does. Running it again with a warm
cache only loads (well under a second of compiled code).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from .envs.lander import VRDLanderEnv
from .envs.planar.vector import VRDPlanarLanderVectorEnv
from .envs.vector import VRDLanderVectorEnv
from .params import LanderParams
from .params_planar import PlanarLanderParams
from .physics import kernel as K
from .physics import planar_kernel as PK
from .physics.model import TableSet, pack
from .simulation import simulate_batch, simulate_drop
from .simulation_planar import simulate_planar_batch, simulate_planar_landing

__all__ = ["warm"]


def _physics() -> None:
    simulate_drop(duration_s=2e-4, record_every=1)  # the kernel's steps, energies, metrics
    simulate_batch([LanderParams()] * (K.PARALLEL_THRESHOLD + 1), duration_s=2e-4)
    tables = TableSet()
    row = pack(LanderParams(), tables)
    K.spring_torque(0.01, row, tables.array)  # what references and figures call
    K.forces(0.1, -1.0, 0.01, 0.0, 0.01, row, tables.array)
    out = np.empty((1, 3))
    K.accelerations_batch(np.zeros((1, 4)), row[None, :], tables.array, np.zeros(1), out)


def _planar() -> None:
    simulate_planar_landing(duration_s=2e-4, record_every=1)  # steps, energies, metrics
    simulate_planar_batch([PlanarLanderParams()] * (PK.PARALLEL_THRESHOLD + 1), duration_s=2e-4)


def _single_env() -> None:
    env = VRDLanderEnv(max_episode_steps=2)
    env.reset(seed=0)
    done = False
    while not done:  # steps, and the episode's info at its end
        _, _, term, trunc, _ = env.step(np.zeros(2, np.float32))
        done = term or trunc
    env.close()


def _vector_env() -> None:
    envs = VRDLanderVectorEnv(2, max_episode_steps=2)
    envs.reset(seed=0)
    for _ in range(3):  # steps, the episodes' infos and the autoreset
        envs.step(np.zeros((2, 2)))
    envs.close()


def _planar_env() -> None:
    envs = VRDPlanarLanderVectorEnv(2, max_episode_steps=2)  # its steps, infos, autoreset
    envs.reset(seed=0)
    for _ in range(3):
        envs.step(np.zeros((2, 4)))
    envs.close()


def warm() -> dict[str, float]:
    """Run each compiled entry point once; returns the seconds each part took."""
    seconds = {}
    for name, part in (("physics", _physics), ("planar physics", _planar),
                       ("single env", _single_env), ("vector env", _vector_env),
                       ("planar env", _planar_env)):
        t0 = time.perf_counter()
        part()
        seconds[name] = time.perf_counter() - t0
    return seconds


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    seconds = warm()
    print("compile cache warm: " + ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

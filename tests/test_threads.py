"""Stepping on several threads: same numbers, the faster choice, exceptions, fork, concurrency."""

import multiprocessing
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import vrd_gym
from vrd_gym.envs.vector import VRDLanderVectorEnv
from vrd_gym.physics import threads as T

N = 200  # landers: 7 blocks, several chunks


def _rollout(env, steps, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        obs, rew, term, trunc, _ = env.step(rng.uniform(-1, 1, (env.num_envs, 2)))
        out.append(np.concatenate([obs.ravel(), rew, term, trunc]))
    return np.array(out)


def test_threads_give_the_serial_numbers():
    results = []
    for parallel in (False, True, None):
        env = VRDLanderVectorEnv(N, parallel=parallel, domain="table5", max_episode_steps=120)
        env.reset(seed=4)
        results.append(_rollout(env, 300))
    assert np.array_equal(results[0], results[1]) and np.array_equal(results[0], results[2])


def _busy(seconds):
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:  # holds the GIL: threads cannot share this work
        pass


def test_stepper_keeps_the_faster_choice():
    def gil_bound(lo, hi):  # a per-call cost and no parallelism: one thread is faster
        _busy(2e-4 + 2e-5 * (hi - lo))
        return hi - lo

    def parallel_friendly(lo, hi):  # releases the GIL: several threads are faster
        time.sleep(3e-4 * (hi - lo))
        return hi - lo

    serial = T.Stepper(threads=2)
    assert serial.threaded  # starts on the threads
    for _ in range(120):
        assert sum(serial.run(gil_bound, (), 16)) == 16
    assert not serial.threaded
    threaded = T.Stepper(threads=2)
    for _ in range(120):
        assert sum(threaded.run(parallel_friendly, (), 16)) == 16
    assert threaded.threaded
    assert not T.Stepper(threads=2, parallel=False).threaded
    assert not T.Stepper(threads=1).threaded


def test_an_exception_in_a_helper_reaches_the_caller():
    def fails_late(lo, hi):
        if hi == 16:
            raise ValueError("the last chunk")
        time.sleep(1e-3)
        return 0

    with pytest.raises(ValueError, match="the last chunk"):
        T.run_blocks(fails_late, (), 16, threads=2)
    assert T.run_blocks(lambda lo, hi: hi - lo, (), 16, threads=2)  # still serves


def test_two_python_threads_stepping_at_once_get_their_own_numbers():
    want = []
    for seed in (1, 2):
        env = VRDLanderVectorEnv(N, parallel=False)
        env.reset(seed=seed)
        want.append(_rollout(env, 200, seed))
    got = [None, None]

    def run(k):
        env = VRDLanderVectorEnv(N, parallel=True)
        env.reset(seed=k + 1)
        got[k] = _rollout(env, 200, k + 1)

    workers = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


def _child_steps(env, conn):
    conn.send(_rollout(env, 50, seed=9))
    conn.close()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork is a POSIX call")
def test_a_process_that_stepped_on_threads_can_fork():
    """A forked child of a process that stepped on threads steps on (on its own threads) and
    gets the parent's numbers; numba's OpenMP layer killed such children."""
    env = VRDLanderVectorEnv(N, parallel=True)
    env.reset(seed=5)
    _rollout(env, 20)
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_child_steps, args=(env, child))
    proc.start()
    from_child = parent.recv() if parent.poll(120) else None
    proc.join(60)
    assert proc.exitcode == 0
    assert np.array_equal(from_child, _rollout(env, 50, seed=9))


def test_stepping_never_starts_numbas_threading_layer():
    code = ("import numpy as np, numba, vrd_gym\n"
            "from vrd_gym.envs.vector import VRDLanderVectorEnv\n"
            "from vrd_gym.simulation import simulate_batch\n"
            "from vrd_gym.params import LanderParams\n"
            "env = VRDLanderVectorEnv(256, parallel=True); env.reset(seed=0)\n"
            "for _ in range(5): env.step(np.zeros((256, 2)))\n"
            "simulate_batch([LanderParams()] * 100, duration_s=0.01)\n"
            "try:\n    numba.threading_layer(); print('started')\n"
            "except ValueError:\n    print('never started')\n")
    root = os.path.dirname(os.path.dirname(vrd_gym.__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=600)
    assert out.stdout.strip() == "never started"


def test_thread_count_from_the_environment(monkeypatch):
    monkeypatch.setenv("VRD_GYM_THREADS", "3")
    assert T.available_threads() == 3
    for bad in ("0", "two"):
        monkeypatch.setenv("VRD_GYM_THREADS", bad)
        with pytest.raises(ValueError, match="VRD_GYM_THREADS"):
            T.available_threads()

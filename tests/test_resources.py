"""Resources: bounded drum-table caches."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from vrd_gym.envs.lander import VRDLanderEnv
from vrd_gym.params import LanderParams
from vrd_gym.physics.kernel import Par
from vrd_gym.physics.model import SPARE_TABLES, TableSet, drum_table
from vrd_gym.physics.synthesis import synthesize
from vrd_gym.simulation import LanderBatch, simulate_drop

DRUM_DOMAIN = {"spring_max_force_N": (212.0, 260.0)}  # a new drum at every reset


def _designs(n):
    return [synthesize(LanderParams(spring_max_force_N=f)) for f in np.linspace(215, 255, n)]


def test_table_set_reuses_released_rows_beyond_its_spare():
    designs = _designs(6)
    tables = TableSet(spare=2)
    rows = [tables.acquire(d) for d in designs[:3]]
    assert rows == [1, 2, 3] and tables.n_designs == 3
    assert tables.acquire(designs[0]) == 1  # a design in use keeps its row
    for r in rows:
        tables.release(r)
    assert tables.n_designs == 3  # row 1 is still held once; 2 and 3 are the spare ones
    tables.release(1)
    assert tables.n_designs == 2  # the oldest released (row 2) dropped
    new = tables.acquire(designs[3])
    assert new == 2  # its row reused
    assert np.array_equal(tables.array[new], drum_table(designs[3]))
    assert tables.acquire(designs[2]) == 3  # a spare design comes back to its own row
    assert tables.row_for(designs[4]) == 4 and tables.n_designs == 4
    assert tables.acquire(None) == 0
    tables.release(0)


def test_randomised_drum_domain_keeps_a_bounded_table_set():
    env = VRDLanderEnv(domain=DRUM_DOMAIN, max_episode_steps=1)
    tables = env._batch.tables
    for seed in range(SPARE_TABLES + 60):
        env.reset(seed=seed)
    assert tables.n_designs <= SPARE_TABLES + 1
    assert tables.array.shape[0] <= 2 * (SPARE_TABLES + 2)


def test_a_lander_reset_to_an_evicted_drum_lands_as_a_fresh_one():
    params = [LanderParams(spring_max_force_N=f, drop_height_m=0.3)
              for f in (215.0, 225.0, 235.0, 245.0)]
    batch = LanderBatch(params[:1])
    batch.tables = TableSet(spare=1)  # one released table kept
    batch._table_of = [0]
    rows = []
    for p in params + params[:1]:  # the first design's table is dropped, then it comes back
        batch.reset_one(0, p)
        rows.append(batch.param_rows[0, Par.TABLE])
    assert batch.tables.n_designs == 2
    assert rows[-1] in rows[1:-1]  # on a row another design held meanwhile
    batch.step(np.array([params[0].effective_hinge_damping]), np.zeros(1, bool), 8000)
    fresh = simulate_drop(params[0], duration_s=8000 * batch.sim_dt, record_every=None)
    got = np.array(list(batch.metrics(0).to_dict().values()), float)
    assert np.array_equal(got, np.array(list(fresh.metrics.to_dict().values()), float),
                          equal_nan=True)


def test_bench_resets_smoke():
    root = str(Path(__file__).resolve().parents[1])  # the experiments package lives there
    if root not in sys.path:
        sys.path.insert(0, root)
    from experiments import bench_resets  # noqa: PLC0415

    res = bench_resets.run(resets=6, report_every=3)
    assert [r["resets"] for r in res["intervals"]] == [3, 6]
    assert all(r["rss_mb"] > 0 and r["mean_reset_ms"] > 0 for r in res["intervals"])
    assert res["intervals"][-1]["drum_tables"] <= 8


def test_warmup_runs_every_compiled_entry_point():
    """``python -m vrd_gym.warmup`` (run by ``make install``) must reach every cached entry
    point, or a user's first call would still wait for a compile."""
    code = (
        "from vrd_gym import warmup\n"
        "from vrd_gym.physics import kernel as K, metrics as M\n"
        "from vrd_gym.envs import _step as S\n"
        "warmup.warm()\n"
        "entries = [K.step_blocks, K.energy_batch, K.start_leapfrog, K.accelerations_batch,\n"
        "           K.spring_torque, K.forces, M.metrics_batch, S.step_one, S.step_blocks,\n"
        "           S.reset_obs, S.episode_infos]\n"
        "print(' '.join(e.__name__ for e in entries if not e.signatures))\n"
    )
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=600)
    assert out.stdout.strip() == ""  # (the names of the entry points it missed)

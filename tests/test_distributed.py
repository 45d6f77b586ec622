"""The backends (vrd_gym.benchmark.backend): the benchmark, the oracle's suite and the
reproduction's maps as tasks, the same results bit for bit on this process and on a local Ray."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from experiments.reproduce import fig11, rollouts
from experiments.reproduce.context import Context, Progress, Settings
from vrd_gym.benchmark import SUITE, evaluate, oracle_suite
from vrd_gym.benchmark.backend import BACKENDS, LocalBackend, RayBackend, make_backend
from vrd_gym.cli import main
from vrd_gym.policies import (
    OraclePolicy,
    OracleSettings,
    join_rollouts,
    make_policy,
    resolve_policies,
    rollout,
)

ROOT = Path(__file__).resolve().parents[1]

#: An oracle budget small enough for a test (the equality holds for any budget).
CHEAP = OracleSettings(popsize=4, starts=(("scale", 0.3),), n_start_bases=1, max_generations=3,
                       patience=2, plans=(1.0,))


def _square_plus(x: float, shift: float) -> float:
    return x * x + shift


def _fails(x: int) -> int:
    raise ValueError(f"task {x} fails")


def _total(values: np.ndarray, k: int) -> float:
    return float(values[:k].sum())


# ============================================================================ local ==
def test_local_backend_maps_in_order_and_reports_progress():
    seen = []
    out = LocalBackend().map(_square_plus, [(x, 1.0) for x in range(5)],
                             progress=lambda done, total: seen.append((done, total)))
    assert out == [1.0, 2.0, 5.0, 10.0, 17.0]
    assert seen == [(i, 5) for i in range(1, 6)]
    assert LocalBackend().map(_square_plus, []) == []


def test_make_backend_checks_its_arguments():
    assert BACKENDS == ("local", "ray")
    assert isinstance(make_backend("local"), LocalBackend)
    with pytest.raises(ValueError, match="backend = 'dask' is not one of local, ray"):
        make_backend("dask")
    with pytest.raises(ValueError, match="needs the ray backend"):
        make_backend("local", address="auto")


def test_join_rollouts_is_the_rollout_of_all_the_seeds():
    policy = make_policy("constant-force")
    config = SUITE["table5"].scenarios[0].config
    whole = rollout(policy, config, n_episodes=5, seed=1000, record=True, record_actions=True)
    parts = [rollout(policy, config, n_episodes=m, seed=1000 + s, record=True,
                     record_actions=True) for s, m in ((0, 2), (2, 1), (3, 2))]
    joined = join_rollouts(parts)
    np.testing.assert_array_equal(joined.returns, whole.returns)
    np.testing.assert_array_equal(joined.lengths, whole.lengths)
    np.testing.assert_equal(joined.infos, whole.infos)  # (NaN entries equal)
    assert joined.params == whole.params
    np.testing.assert_array_equal(joined.actions, whole.actions)
    for key, value in whole.histories.items():
        np.testing.assert_array_equal(joined.histories[key], value)
    with pytest.raises(ValueError, match="at least one"):
        join_rollouts([])


def test_the_task_size_does_not_change_the_benchmark_of_the_heuristics():
    # (physics and control laws row by row; a trained agent's network may round differently
    # for small batches, which is why every backend splits the same way)
    policies = [make_policy("passive-vrd"), make_policy("constant-force")]
    groups = [SUITE["nominal"], SUITE["table5"]]
    one = evaluate(policies, groups, episodes=7)
    split = evaluate(policies, groups, episodes=7, task_episodes=3)
    assert one.episodes_frame().equals(split.episodes_frame())
    with pytest.raises(ValueError, match="task_episodes = 0 must be at least 1"):
        evaluate(policies, groups, task_episodes=0)


def test_evaluate_command_backend_errors(capsys):
    assert main(["evaluate", "--address", "auto"]) == 2
    assert "--address: needs --backend ray" in capsys.readouterr().err
    assert main(["evaluate", "--backend", "ray", "--num-cpus", "0"]) == 2
    assert "--num-cpus: must be at least 1; got 0" in capsys.readouterr().err
    assert main(["evaluate", "--task-episodes", "0"]) == 2
    assert "--task-episodes: must be at least 1; got 0" in capsys.readouterr().err
    assert main(["oracle", "--address", "auto"]) == 2
    assert "--address" in capsys.readouterr().err


# ============================================================================== ray ==


@pytest.fixture(scope="module")
def ray_backend(ray_session):
    backend = RayBackend()  # the session's local Ray (2 CPUs)
    yield backend
    backend.close()  # it did not start Ray: the session's stays


@pytest.mark.optional
@pytest.mark.slow
def test_ray_backend_maps_like_the_local_one(ray_backend):
    tasks = [(x, 0.5) for x in range(7)]
    seen = []
    out = ray_backend.map(_square_plus, tasks, progress=lambda d, t: seen.append((d, t)))
    assert out == LocalBackend().map(_square_plus, tasks)
    assert sorted(seen) == [(i, 7) for i in range(1, 8)]
    assert ray_backend.workers == 2
    # a shared argument (one object in several tasks) is shipped once and read by each
    big = np.arange(100_000, dtype=np.float64)
    assert ray_backend.map(_total, [(big, k) for k in (1, 10, 100)]) == [0.0, 45.0, 4950.0]
    # a task's error reaches the caller as its own type
    with pytest.raises(ValueError, match="task 3 fails"):
        ray_backend.map(_fails, [(3,)])


@pytest.mark.optional
@pytest.mark.slow
def test_evaluate_on_ray_is_bit_for_bit_the_local_evaluation(ray_backend, tmp_path,
                                                              monkeypatch):
    pytest.importorskip("stable_baselines3")
    monkeypatch.setenv("VRD_GYM_CACHE", str(tmp_path / "local"))
    groups = [SUITE["nominal"], SUITE["table5"], SUITE["gravity"]]

    def policies() -> list:
        found = resolve_policies("passive-vrd,constant-force,ppo", ROOT / "agents" / "pretrained")
        return [*found, OraclePolicy(CHEAP, max_episodes=2, progress=False)]

    local = evaluate(policies(), groups, episodes=5, task_episodes=2)
    monkeypatch.setenv("VRD_GYM_CACHE", str(tmp_path / "ray"))  # the oracle optimises anew
    far = evaluate(policies(), groups, episodes=5, task_episodes=2, backend=ray_backend)
    a, b = local.episodes_frame(), far.episodes_frame()
    assert len(a) == 3 * (1 + 5 + 7) + (1 + 2 + 7) and a.equals(b)
    for ra, rb in zip(local.results, far.results, strict=True):
        assert ra.metrics == pytest.approx(rb.metrics, nan_ok=True, rel=0, abs=0)
        assert ra.normalised_score == rb.normalised_score or \
            (np.isnan(ra.normalised_score) and np.isnan(rb.normalised_score))
    # the driver stored the oracle's landings that the Ray tasks optimised (identical landings
    # once: the gravity group's Earth is the nominal drop)
    stored = sorted(p.name for p in (tmp_path / "ray" / "oracle").glob("*.json"))
    assert len(stored) == 9 and stored == sorted(
        p.name for p in (tmp_path / "local" / "oracle").glob("*.json"))


@pytest.mark.optional
@pytest.mark.slow
def test_evaluate_command_on_ray_prints_the_local_numbers(ray_session, capsys):
    pytest.importorskip("stable_baselines3")
    args = ["evaluate", "--policies", "passive-linear,skyhook-ratchet,ppo", "--suite",
            "table5,drop-height", "--episodes", "4", "--json"]
    assert main(args) == 0
    local = json.loads(capsys.readouterr().out)
    assert main([*args, "--backend", "ray"]) == 0
    far = json.loads(capsys.readouterr().out)
    local.pop("wall_time_s"), far.pop("wall_time_s")
    assert far == local


@pytest.mark.optional
@pytest.mark.slow
def test_oracle_suite_on_ray_is_the_local_one(ray_backend, tmp_path):
    groups = [SUITE["nominal"], SUITE["table5"]]
    local = oracle_suite(groups, episodes=2, settings=CHEAP, cache=tmp_path / "a",
                         progress=False)
    far = oracle_suite(groups, episodes=2, settings=CHEAP, cache=tmp_path / "b",
                       progress=False, backend=ray_backend)
    assert [row[:3] for row in far] == [row[:3] for row in local]
    for (*_, ra), (*_, rb) in zip(local, far, strict=True):
        assert ra.key == rb.key and ra.episode_return == rb.episode_return
        np.testing.assert_array_equal(ra.actions, rb.actions)
        assert ra.history == rb.history and ra.evaluations == rb.evaluations
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == \
        sorted(p.name for p in (tmp_path / "a").iterdir())
    # now from the driver's cache: nothing to optimise, nothing submitted
    again = oracle_suite(groups, episodes=2, settings=CHEAP, cache=tmp_path / "b",
                         progress=False, backend=ray_backend)
    assert all(r.from_cache for *_, r in again)


@pytest.mark.optional
@pytest.mark.slow
def test_the_reproduction_maps_on_ray_are_the_local_ones(ray_backend, tmp_path):
    settings = Settings.coarse()

    def context(backend):
        ctx = Context(settings, tmp_path, Progress(False), backend=backend)
        ctx.task_landings = 37  # Figure 11's 160 and 100 drops in several tasks
        return ctx

    local, far = context(LocalBackend()), context(ray_backend)
    a, b = fig11.compute(local), fig11.compute(far)
    for key in ("mg", "gr"):
        for name, value in a[key].items():
            np.testing.assert_array_equal(b[key][name], value, err_msg=f"{key} {name}")
    assert a["effects"] == b["effects"]
    policies = resolve_policies("passive-vrd,constant-force", None)
    xs, ys = fig11.grid("lander_mass_kg", 5), fig11.grid("gravity_m_s2", 4)
    ma = rollouts._rollout_maps(local, policies, "lander_mass_kg", "gravity_m_s2", xs, ys,
                                lambda n=1: None)
    mb = rollouts._rollout_maps(far, policies, "lander_mass_kg", "gravity_m_s2", xs, ys,
                                lambda n=1: None)
    assert list(ma) == ["passive-vrd", "constant-force"] == list(mb)
    for name in ma:
        for key, value in ma[name].items():
            np.testing.assert_array_equal(mb[name][key], value)
            assert value.shape == (4, 5)
    # the points are the landings of the rollouts' own adapter, one by one
    one = rollouts.run_landing(policies[1], {"domain": {"lander_mass_kg": float(xs[2]),
                                                        "gravity_m_s2": float(ys[3])}})
    assert ma["constant-force"]["episode_return"][3, 2] == one.info["episode_return"]

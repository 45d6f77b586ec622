"""Smoke tests of the speed benchmarks: they run end to end and report what they promise.

Speed itself is never asserted here (the machines are noisy); the benchmarks print ratios
against references measured in the same run.
"""

import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the experiments package lives at the repository root
    sys.path.insert(0, str(ROOT))

from experiments import bench_env, bench_physics, bench_scale  # noqa: E402


def positive(x) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0.0


def test_bench_physics_reports_every_figure(capsys):
    res = bench_physics.run(quick=True)  # the small scale: every figure, in a few seconds
    assert res["quick"] and res["sizes"][0] == 1
    for spring in ("vrd", "linear"):
        for n in res["sizes"]:
            for key in ("ns_per_lander_substep", "substeps_per_s"):
                assert positive(res[f"{spring}_N{n}_{key}"]), (spring, n, key)
    assert positive(res[f"vrd_N{res['sizes'][1]}_one_thread_ns_per_lander_substep"])
    for key in ("drops_per_s", "batched_drops_per_s", "reference_drop_s", "speedup_vs_reference"):
        assert positive(res[key])
    # the timed drop is the core's default step over the run's duration
    assert res["substeps_per_drop"] == round(res["duration_s"] / res["sim_dt"])
    assert res["threads"] >= 1 and res["cpu_count"] >= 1
    for spring, friction in bench_physics.PLANAR_CASES:
        for n in res["sizes"]:
            key = f"planar_{spring}_mu{friction:g}_N{n}"
            for suffix in ("_ns_per_lander_substep", "_one_third_ns_per_lander_substep",
                           "_ratio_to_one_third"):
                assert positive(res[key + suffix]), key + suffix
    for key in ("planar_landing_s", "planar_reference_landing_s", "planar_speedup_vs_reference"):
        assert positive(res[key])
    assert res["planar_substeps_per_landing"] == round(res["duration_s"] / res["planar_sim_dt"])
    bench_physics._print(res)  # the table prints from the result alone, every figure in it
    out = capsys.readouterr().out
    assert "smoke run" in out and "speed-up over the scipy reference" in out


@pytest.mark.slow
def test_bench_env_reports_both_vector_timings(capsys):
    res = bench_env.run(steps=300, repeats=1, sizes=(16,), steady_warmup=20, first_step_tries=1,
                        render_frames=20)
    assert positive(res["single"]["ratio_10_substeps"])
    render = res["render"]
    assert render["frames"] == 20 and positive(render["frame_s"]) and positive(render["step_s"])
    assert render["frame_over_step"] == render["frame_s"] / render["step_s"]
    for name in ("vector", "loaded"):  # idle, and with a busy process
        row = res[name]["16"]
        for prefix in ("", "steady_"):
            for key in ("cartpole_steps_per_s", "vrd_serial_steps_per_s",
                        "vrd_parallel_steps_per_s", "vrd_default_steps_per_s",
                        "ratio_serial", "ratio_parallel", "ratio_default"):
                assert positive(row[prefix + key]), (name, prefix + key)
    assert 0.0 < res["first_step_s"] <= res["first_step_process_wall_s"]
    assert positive(res["first_make_vec_step_s"])
    bench_env._print(res)  # the table prints from the result alone, every figure in it
    out = capsys.readouterr().out
    assert "steady state, after 20 steps" in out and "ratio threads" in out
    assert "with a busy process" in out
    assert f"a frame costs {render['frame_over_step']:.1f} steps" in out
    assert f"{res['single']['ratio_10_substeps']:.2f}" in out


@pytest.mark.slow
@pytest.mark.optional
def test_bench_scale_reports_both_wall_times_and_the_projection(ray_session):
    res = bench_scale.run("nominal", episodes=1, overhead_tasks=10, train_decisions=0,
                          cores=100, policies="passive-vrd,constant-force")
    assert res["landings"] == 1 and res["identical"] is True
    for key in ("local_wall_s", "ray_wall_s", "speedup", "landing_s_mean", "ray_start_s",
                "overhead_per_task_s"):
        assert positive(float(res[key])), key
    assert res["ray_workers"] == 2  # the session's Ray
    assert set(res["rollout_task_s"]) == {"passive-vrd", "constant-force"}
    b = res["projection"]["benchmark"]
    assert b["oracle_tasks"] > 0 and b["rollout_tasks"] > 0 and b["policies"] == 4
    assert 0.0 < b["cluster_s"] < b["serial_s"] + res["ray_start_s"] + res["ray_first_tasks_s"]
    assert "sweep" not in res["projection"]  # (no training measured)
    text = bench_scale.report(res)
    assert "identical results: yes" in text and "projection on 100 cores" in text
    # the schedule: longest first, each task's overhead added
    assert bench_scale._schedule([3.0, 1.0, 1.0, 1.0], 2, 0.0) == 3.0
    assert bench_scale._schedule([1.0] * 4, 2, 0.5) == 3.0

"""Smoke tests of the two speed benchmarks: they run end to end and report what they promise.

Speed itself is never asserted here (the machines are noisy); the benchmarks print ratios
against references measured in the same run.
"""

import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the experiments package lives at the repository root
    sys.path.insert(0, str(ROOT))

from experiments import bench_env, bench_physics  # noqa: E402


def positive(x) -> bool:
    return isinstance(x, float) and math.isfinite(x) and x > 0.0


def test_bench_physics_reports_every_figure(capsys):
    res = bench_physics.run(repeats=1)
    for spring in ("vrd", "linear"):
        for n in (1, 1024):
            assert positive(res[f"{spring}_N{n}_ns_per_lander_substep"])
            assert math.isclose(res[f"{spring}_N{n}_substeps_per_s"],
                                1e9 / res[f"{spring}_N{n}_ns_per_lander_substep"])
    for key in ("drops_per_s", "batched_drops_per_s", "reference_drop_s", "speedup_vs_reference"):
        assert positive(res[key])
    assert res["substeps_per_drop"] == round(res["duration_s"] / res["sim_dt"])
    for spring, friction in (("vrd", 0.0), ("linear", 0.0), ("vrd", 0.3)):
        for n in (1, 1024):
            key = f"planar_{spring}_mu{friction:g}_N{n}"
            assert positive(res[key + "_ns_per_lander_substep"])
            assert math.isclose(res[key + "_ratio_to_one_third"],
                                res[key + "_ns_per_lander_substep"]
                                / res[key + "_one_third_ns_per_lander_substep"])
    for key in ("planar_landing_s", "planar_reference_landing_s", "planar_speedup_vs_reference"):
        assert positive(res[key])


def test_bench_env_reports_both_vector_timings(capsys):
    res = bench_env.run(steps=300, repeats=1, sizes=(16,), steady_warmup=20, first_step_tries=1)
    assert positive(res["single"]["ratio_10_substeps"])
    row = res["vector"]["16"]
    for prefix in ("", "steady_"):
        for key in ("cartpole_steps_per_s", "vrd_serial_steps_per_s", "vrd_parallel_steps_per_s"):
            assert positive(row[prefix + key])
        assert math.isclose(row[prefix + "ratio_parallel"],
                            row[prefix + "vrd_parallel_steps_per_s"]
                            / row[prefix + "cartpole_steps_per_s"])
    assert 0.0 < res["first_step_s"] <= res["first_step_process_wall_s"]
    bench_env._print(res)  # the table prints from the result alone
    out = capsys.readouterr().out
    assert "steady state, after 20 steps" in out and "ratio threads" in out

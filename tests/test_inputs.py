"""Every input a user can give is answered: a one-line error naming the option or field, its
value and its valid range (before anything long runs), or a correct result; no traceback, NaN
or half-written file. One test per case of the inputs review, grouped by where the input goes:
the parameters, the environment's actions, arguments and reset options, its info, the
``vrd-gym simulate`` and ``vrd-gym evaluate`` commands, the oracle's cache and the results
folders."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vrd_gym.simulation as simulation
from vrd_gym.atomic import atomic_folder, atomic_write_text, check_writable_folder
from vrd_gym.benchmark import SUITE, evaluate, write_report
from vrd_gym.benchmark import report as report_module
from vrd_gym.benchmark import runner as benchmark_runner
from vrd_gym.cli import main
from vrd_gym.envs import EnvConfig, VRDLanderEnv, VRDLanderVectorEnv, _config
from vrd_gym.params import MAX_TOUCHDOWN_SPEED_M_S, LanderParams
from vrd_gym.physics.synthesis import synthesize
from vrd_gym.policies import make_policy, rollout
from vrd_gym.policies.oracle import OraclePolicy, OracleSettings, oracle_schedule
from vrd_gym.policies.oracle import optimiser as oracle_optimiser
from vrd_gym.simulation import (
    ENERGY_TOLERANCE,
    MAX_RECORDED_SAMPLES,
    MAX_SUBSTEPS,
    EnergyBalanceWarning,
    check_sim_dt,
    simulate_drop,
)

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "agents" / "pretrained"
#: A small optimiser budget for the cache's tests (any budget gives a valid result).
FAST = OracleSettings(popsize=6, starts=(("scale", 0.3),), n_start_bases=1, max_generations=6,
                      prune_after=2, patience=3)


def one_line_error(capsys, argv: list[str], *names: str) -> str:
    """Run the command line; it must exit 2 with one line on stderr naming ``names``."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    for name in names:
        assert name in err, (name, err)
    return err


# ============================================================= the parameters ==
@pytest.mark.parametrize("name", ["lander_mass_kg", "gravity_m_s2", "drop_height_m",
                                  "ground_stiffness_N_per_m", "spring_max_force_N"])
@pytest.mark.parametrize("bad", [None, True, False, "1.0", [1.0], 1j, {"x": 1}])
def test_a_number_field_takes_only_a_real_number(name, bad):
    with pytest.raises(ValueError, match=rf"{name} must be a number in [\[(]"):
        LanderParams(**{name: bad})


def test_the_optional_fields_take_none_and_numpy_numbers_are_numbers():
    p = LanderParams(leg_inertia_kgm2=None, touchdown_velocity_m_s=None,
                     lander_mass_kg=np.float32(0.9), leg_mass_kg=np.float64(0.02))
    assert isinstance(p.lander_mass_kg, float) and p.lander_mass_kg == pytest.approx(0.9)
    assert LanderParams(spring_model="linear", spring_rate_Nm_per_rad=np.int64(5)) \
        .spring_rate_Nm_per_rad == 5.0


def test_a_set_down_is_physics_but_not_an_environment_episode():
    # the library: a drop of 0 is a set-down at rest, finite except the undefined ratio
    m = simulate_drop(LanderParams(drop_height_m=0.0), duration_s=0.2, record_every=None).metrics
    assert m.touchdown_velocity == 0.0 and math.isnan(m.peak_over_best)
    assert math.isfinite(m.peak_deceleration) and m.energy_balance_error < 1e-6
    # the environment normalises its reward by the drop: no drop, no episode
    for kwargs, name in [({"drop_height": 0.0}, "drop_height"),
                         ({"touchdown_velocity": 0.0}, "touchdown_velocity"),
                         ({"drop_height": (0.0, 0.5)}, "drop_height"),
                         ({"domain": {"drop_height_m": 0.0}}, "drop_height_m"),
                         ({"domain": {"touchdown_velocity_m_s": (0.0, 1.0)}},
                          "touchdown_velocity_m_s"),
                         ({"params": LanderParams(drop_height_m=0.0)}, "drop_height_m")]:
        with pytest.raises(ValueError, match=rf"{name}.*(valid range \(0|gives no drop)"):
            VRDLanderEnv(**kwargs)
    env = VRDLanderEnv()
    for options in ({"drop_height_m": 0.0}, {"params": LanderParams(touchdown_velocity_m_s=0.0)}):
        with pytest.raises(ValueError, match="gives no drop"):
            env.reset(seed=0, options=options)


@pytest.mark.parametrize("changes, name", [
    ({"touchdown_velocity_m_s": 1e308}, "touchdown_velocity_m_s"),
    ({"touchdown_velocity_m_s": MAX_TOUCHDOWN_SPEED_M_S * 1.01}, "touchdown_velocity_m_s"),
    ({"drop_height_m": 1e6}, "drop_height_m"),
    ({"gravity_m_s2": 1e308}, "drop_height_m"),
    ({"leg_length_m": 1e300}, "leg_length_m"),
    ({"ground_friction": 1e308}, "ground_friction"),
    ({"ground_damping_Ns_per_m": 1e100}, "ground_damping_Ns_per_m"),
])
def test_values_beyond_the_models_scale_are_refused_naming_the_field(changes, name):
    with pytest.raises(ValueError, match=name):
        LanderParams(**changes)


def test_the_largest_touchdown_speed_is_a_finite_landing():
    m = simulate_drop(LanderParams(touchdown_velocity_m_s=MAX_TOUCHDOWN_SPEED_M_S),
                      duration_s=0.1, record_every=None).metrics
    assert m.crashed and math.isfinite(m.peak_deceleration)
    assert m.energy_balance_error < ENERGY_TOLERANCE * m.energy_initial


@pytest.mark.parametrize("r1", [1e3, 1.0e-9, 1e300])
def test_a_drum_that_cannot_be_synthesised_names_the_pulley_and_its_range(r1):
    p = LanderParams(spring_pulley_radius_m=r1)
    with pytest.raises(ValueError, match="spring_pulley_radius_m") as info:
        simulate_drop(p, record_every=None)
    lo, hi = (float(x) for x in re.search(r"valid range of spring_pulley_radius_m is "
                                          r"\[([^,]+), ([^\]]+)\]", str(info.value)).groups())
    # the range it gives is the one that works, at both ends
    for r in (lo * 1.01, hi * 0.99):
        design = synthesize(p.replace(spring_pulley_radius_m=r))
        assert design.alpha.size >= 3
    for r in (lo * 0.9, hi * 1.1):
        with pytest.raises(ValueError, match="spring_pulley_radius_m"):
            synthesize(p.replace(spring_pulley_radius_m=r))


@pytest.mark.parametrize("changes", [{"spring_max_force_N": 1e300},
                                     {"drum_centre_distance_m": 1e300}])
def test_a_drum_synthesis_that_overflows_names_the_drums_fields(changes):
    with pytest.raises(ValueError, match="drum synthesis overflows.*spring_max_force_N"):
        simulate_drop(LanderParams(**changes), record_every=None)


# ============================================================ the step, the run ==
def test_a_step_too_coarse_for_the_lander_is_refused_before_the_run():
    with pytest.raises(ValueError, match=r"sim_dt = 0.003 s is too coarse.*valid range of "
                                         r"sim_dt \(0, 0.000632"):
        simulate_drop(sim_dt=3e-3)
    # the stiffness that sets it is named, with its value
    with pytest.raises(ValueError, match=r"ground_stiffness_N_per_m = 1e\+09"):
        check_sim_dt(LanderParams(ground_stiffness_N_per_m=1e9), 5e-5)
    # the step it names as the largest is accepted
    dt = float(re.search(r"\(0, ([0-9.e-]+)\] s", str(pytest.raises(
        ValueError, check_sim_dt, LanderParams(leg_mass_kg=1e-4), 5e-5).value)).group(1))
    check_sim_dt(LanderParams(leg_mass_kg=1e-4), dt * 0.999)


@pytest.mark.parametrize("kwargs, name", [
    ({"duration_s": 1e308}, "duration_s"), ({"duration_s": 1e6}, "duration_s"),
    ({"sim_dt": 1e-300}, "duration_s"), ({"duration_s": math.inf}, "duration_s"),
    ({"duration_s": True}, "duration_s"), ({"sim_dt": "5e-5"}, "sim_dt"),
    ({"record_every": 0}, "record_every"), ({"record_every": 1.5}, "record_every"),
    ({"duration_s": 11.0, "record_every": 1}, "duration_s"),
])
def test_a_run_beyond_its_bounds_is_refused_before_it_starts(kwargs, name):
    with pytest.raises(ValueError, match=name):
        simulate_drop(**{"record_every": None, **kwargs})
    assert MAX_SUBSTEPS * 5e-5 == 5000.0 and MAX_RECORDED_SAMPLES * 5e-5 == 10.0


def test_an_energy_balance_beyond_the_tolerance_warns(monkeypatch):
    m = simulate_drop(record_every=None).metrics  # the default step: well within
    assert m.energy_balance_error < 1e-3 * ENERGY_TOLERANCE * m.energy_initial * 100
    monkeypatch.setattr(simulation, "ENERGY_TOLERANCE", 1e-12)
    with pytest.warns(EnergyBalanceWarning, match=r"energy balance.*sim_dt = 5e-05"):
        simulate_drop(record_every=None)
    with pytest.warns(EnergyBalanceWarning):
        simulation.simulate_batch([LanderParams()], duration_s=0.2)


# ========================================================= the environment's actions ==
def test_a_strided_action_is_the_same_action():
    a, b = VRDLanderEnv(), VRDLanderEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    batch = np.array([[0.3, 7.0, -0.5], [0.8, 7.0, 0.2]])  # column 0 and column 2
    for col in (0, 2, 0):
        view = batch[:, col]
        assert not view.flags.c_contiguous
        oa = a.step(view)
        ob = b.step(view.copy())
        np.testing.assert_array_equal(oa[0], ob[0])
        assert oa[1] == ob[1]
    # a reversed view, a float16 one and integers are actions too
    a.step(np.array([1.0, -1.0])[::-1])
    a.step(np.array([0.5, 1.0], np.float16))
    a.step(np.array([0, 1]))


@pytest.mark.parametrize("action, what", [
    (np.zeros((1, 2)), r"got shape \(1, 2\)"), (np.zeros((2, 1)), r"got shape \(2, 1\)"),
    (np.zeros(3), r"got shape \(3,\)"), (np.float32(0.5), r"got shape \(\)"),
    (np.array([0.5 + 1j, 0.2]), "complex"), (np.array([True, False]), "bool"),
    ("ab", "strings"), (["a", "b"], "strings"), ([0.1, None], "objects"),
    ([[0.1], [0.2, 0.3]], "action must be"), (None, "objects"),
])
def test_an_action_of_the_wrong_kind_is_refused_naming_what_was_given(action, what):
    env = VRDLanderEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be an array of shape \(2,\)") as info:
        env.step(action)
    assert re.search(what, str(info.value)), str(info.value)
    env.step(np.zeros(2, np.float32))  # still usable


@pytest.mark.parametrize("actions, what", [
    (np.zeros((2, 3)), r"got shape \(2, 3\)"), (np.zeros(6), r"got shape \(6,\)"),
    (np.zeros((3, 2), complex), "complex"), (np.zeros((3, 2), bool), "bool"),
])
def test_the_vector_env_never_reshapes_an_action_batch(actions, what):
    venv = VRDLanderVectorEnv(3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be a real array of shape \(3, 2\)") \
            as info:
        venv.step(actions)
    assert re.search(what, str(info.value))
    wide = np.zeros((3, 4))
    venv.step(wide[:, ::2])  # a strided batch of the right shape: an action batch


# ========================================================== the environment's arguments ==
@pytest.mark.parametrize("kwargs, pattern", [
    ({"w_peak": -1.0}, r"w_peak = -1.0 is outside its valid range \[0, 1e\+06\]"),
    ({"w_crash": -0.1}, "w_crash"), ({"w_rebound": 1e308}, "w_rebound"),
    ({"c_max": 1e300}, r"c_max = 1e\+300 is outside its valid range \(0, 10\]"),
    ({"c_min": 10.0, "c_max": 10.0}, r"c_min = 10.0 is outside its valid range \[0, 10\)"),
    ({"c_max": 1j}, "c_max must be a number"),
    ({"settle_clearance": -0.01}, r"settle_clearance = -0.01 .*\[0, 1\]"),
    ({"settle_energy_fraction": 2.0}, r"settle_energy_fraction = 2.0 .*\[0, 1\]"),
    ({"settle_time": 1e308}, "settle_time"),
    ({"sensor_noise": "abc"}, r"sensor_noise = 'abc' must be a standard deviation"),
    ({"sensor_noise": None}, "sensor_noise"), ({"sensor_noise": True}, "sensor_noise"),
    ({"sensor_noise": [0.1] * 8}, "sensor_noise"), ({"sensor_noise": 1j}, "sensor_noise"),
    ({"sensor_noise": {"a": 1}}, "sensor_noise"), ({"sensor_noise": 11.0}, "sensor_noise"),
    ({"action_mode": ["damping"]}, "action_mode"), ({"spring": 5}, "spring"),
    ({"sim_dt": 1e-300}, r"ctrl_dt = 0.001 s at sim_dt = 1e-300 s"),
    ({"sim_dt": 3e-3, "ctrl_dt": 3e-3}, "sim_dt = 0.003 s is too coarse"),
    ({"domain": {"ground_stiffness_N_per_m": (4000.0, 1e9)}},
     r"too coarse.*domain\['ground_stiffness_N_per_m'\] = 1000000000.0"),
])
def test_an_environment_argument_out_of_range_is_refused_naming_it(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        VRDLanderEnv(**kwargs)
    with pytest.raises(ValueError, match=pattern):
        VRDLanderVectorEnv(2, **kwargs)


def test_a_weight_of_zero_and_a_clearance_of_zero_are_valid():
    env = VRDLanderEnv(w_peak=0.0, w_rebound=0.0, w_bottom=0.0, w_crash=0.0,
                       settle_clearance=0.0, settle_energy_fraction=0.0)
    env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(2))
    assert r == 0.0


@pytest.mark.parametrize("options, pattern", [
    ([1, 2], "options must be a mapping"), ("abc", "options must be a mapping"),
    ((("lander_mass_kg", 1.0),), "options must be a mapping"),
    ({1: 2}, "options keys must be names"),
    ({"lander_mass_kg": None}, r"lander_mass_kg must be a number in \(0, inf\); got None"),
    ({"gravity_m_s2": None}, "gravity_m_s2 must be a number"),
    ({"gravity_m_s2": np.array([1.0])}, "gravity must be a positive number"),
    ({"gravity_m_s2": 1j}, "gravity must be a positive number"),
    ({"lander_mass_kg": "x"}, "lander_mass_kg"), ({"lander_mass_kg": -1.0}, "lander_mass_kg"),
    ({"lander_mass_kg": (1.0, 2.0, 3.0)}, "lander_mass_kg"),
    ({"lander_mass_kg": {"choices": []}}, "choices"), ({"params": 3}, r"options\['params'\]"),
    ({"foo": 1.0}, "unknown parameter"), ({"spring_pulley_radius_m": 1e3},
                                           "spring_pulley_radius_m"),
])
def test_bad_reset_options_are_refused_naming_them(options, pattern):
    env = VRDLanderEnv()
    with pytest.raises(ValueError, match=pattern):
        env.reset(seed=0, options=options)
    env.reset(seed=0)  # still usable
    venv = VRDLanderVectorEnv(2)
    with pytest.raises(ValueError, match=pattern):
        venv.reset(seed=0, options=options)


# ================================================================ the info, NaN-free ==
def test_the_info_never_holds_nan_and_undefined_is_inf():
    def last_info(env, action) -> dict[str, Any]:
        env.reset(seed=0)
        while True:
            *_, term, trunc, info = env.step(action)
            if term or trunc:
                return info

    # cut before the inversion point: the inversion and bottom-out times never came
    short = last_info(VRDLanderEnv(max_episode_steps=5), np.zeros(2))
    # a landing that bottoms out, and one that does not
    full = last_info(VRDLanderEnv(), np.array([-1.0, -1.0]))
    held = last_info(VRDLanderEnv(), np.array([0.0, 1.0]))
    for info in (short, full, held):
        for key, value in info.items():
            assert not (isinstance(value, float) and math.isnan(value)), key
    assert short["inversion_time"] == short["deceleration_time"] == math.inf
    assert short["bottom_out_time"] == math.inf and not short["inverted"]
    assert full["bottomed_out"] and math.isfinite(full["bottom_out_time"])
    assert not held["bottomed_out"] and held["bottom_out_time"] == math.inf
    assert math.isfinite(held["inversion_time"]) and held["inverted"]
    # the vector env's compiled infos: the same numbers
    venv = VRDLanderVectorEnv(2, max_episode_steps=5)
    venv.reset(seed=0)
    for _ in range(5):
        *_, infos = venv.step(np.zeros((2, 2)))
    for key in short:
        assert infos[key][0] == short[key], key
        if infos[key].dtype.kind == "f":
            assert not np.isnan(infos[key]).any()


def test_an_episode_beyond_the_energy_tolerance_warns_once(monkeypatch):
    monkeypatch.setattr(_config, "ENERGY_TOLERANCE", 1e-12)
    env = VRDLanderEnv(max_episode_steps=20)
    with pytest.warns(UserWarning, match="energy balance of an episode"):
        env.reset(seed=0)
        for _ in range(20):
            env.step(np.zeros(2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per configuration
        env.episode_info()


# ======================================================================= simulate ==
@pytest.mark.parametrize("argv, names", [
    (["--sim-dt", "1e-300"], ["--duration", "--sim-dt", "valid range of duration_s"]),
    (["--duration", "1e308"], ["--duration", "valid range of duration_s"]),
    (["--duration", "1e6"], ["--duration", "(0, 5000] s"]),
    (["--touchdown-velocity", "1e308"], ["--touchdown-velocity", "[0, 100]"]),
    (["--drop-height", "1e6"], ["--drop-height", "valid range of drop_height_m"]),
    (["--sim-dt", "3e-3"], ["--sim-dt", "too coarse", "valid range of sim_dt"]),
    (["--ground-friction", "1e308"], ["--ground-friction", "[0, 10]"]),
    (["--duration", "11", "--plot", "x.png"], ["--duration", "samples"]),
])
def test_simulate_refuses_in_one_line(capsys, argv, names, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line_error(capsys, ["simulate", *argv], *names)


def test_simulate_checks_the_plot_before_the_simulation(capsys, tmp_path, monkeypatch):
    def no(*args, **kwargs):
        raise AssertionError("simulated before checking the plot path")

    (tmp_path / "a-file").write_text("")
    monkeypatch.setattr("vrd_gym.cli.simulate_drop", no)
    one_line_error(capsys, ["simulate", "--plot", str(tmp_path / "a-file" / "drop.png")],
                   "--plot", "is a file, not a folder")
    one_line_error(capsys, ["simulate", "--plot", str(tmp_path / "drop.txt")],
                   "--plot", "suffix", ".png")
    (tmp_path / "dir.png").mkdir()
    one_line_error(capsys, ["simulate", "--plot", str(tmp_path / "dir.png")], "--plot",
                   "is a folder")


def test_simulate_writes_the_plot_whole(capsys, tmp_path):
    png = tmp_path / "out" / "drop.png"
    assert main(["simulate", "--duration", "0.2", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in png.parent.iterdir()) == ["drop.png"]  # no temporary left


def test_simulate_refuses_a_landing_beyond_the_energy_tolerance(capsys, monkeypatch):
    monkeypatch.setattr(simulation, "ENERGY_TOLERANCE", 1e-12)
    err = one_line_error(capsys, ["simulate", "--duration", "0.2"], "--sim-dt",
                         "energy balance", "tolerance 1e-12")
    assert "peak deceleration" not in capsys.readouterr().out + err


# ======================================================================= evaluate ==
def _model_folder(tmp_path: Path, name: str, content: bytes | None) -> Path:
    d = tmp_path / name
    d.mkdir()
    if content is not None:
        (d / "model.zip").write_bytes(content)
    return d


@pytest.mark.parametrize("content, what", [
    (b"", "BadZipFile"),
    ((PRETRAINED / "ppo" / "model.zip").read_bytes()[:4000], "BadZipFile"),
    (None, "zip-without-data"),
])
def test_evaluate_refuses_a_broken_model_file_in_one_line(capsys, tmp_path, content, what):
    if content is None:  # a zip file that is not a stable-baselines3 model
        d = _model_folder(tmp_path, "agent", None)
        with zipfile.ZipFile(d / "model.zip", "w") as zf:
            zf.writestr("readme.txt", "not a model")
        what = "KeyError"
    else:
        d = _model_folder(tmp_path, "agent", content)
    one_line_error(capsys, ["evaluate", "--policies", str(d), "--suite", "nominal"],
                   "--policies", str(d / "model.zip"), "not a readable stable-baselines3 model",
                   what)


@pytest.mark.optional
def test_evaluate_refuses_a_corrupt_vecnormalize_in_one_line(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    d = tmp_path / "agent"
    shutil.copytree(PRETRAINED / "ppo", d)
    (d / "vecnormalize.pkl").write_bytes(b"garbage\n")
    one_line_error(capsys, ["evaluate", "--policies", str(d), "--suite", "nominal"],
                   "--policies", "vecnormalize.pkl", "not a readable VecNormalize file")
    (d / "vecnormalize.pkl").write_bytes(__import__("pickle").dumps({"not": "a VecNormalize"}))
    one_line_error(capsys, ["evaluate", "--policies", str(d), "--suite", "nominal"],
                   "vecnormalize.pkl", "not a VecNormalize")
    (d / "run.json").write_text("{truncated")
    one_line_error(capsys, ["evaluate", "--policies", str(d), "--suite", "nominal"],
                   "run.json", "not a readable run.json")


@pytest.mark.parametrize("argv, names", [
    (["--suite", ""], ["--suite", "no scenario group given", "valid: all"]),
    (["--suite", " , "], ["--suite", "no scenario group given"]),
    (["--agents-dir", "/nowhere/at/all"], ["--agents-dir", "is not a folder"]),
    (["--policies", "agents", "--agents-dir", "EMPTY"], ["--policies agents", "holds no agent"]),
    (["--policies", ","], ["--policies", "no policy given"]),
    (["--out", "FILE/results"], ["--out", "is a file, not a folder"]),
    (["--out", "FILE"], ["--out", "exists and is not a folder"]),
])
def test_evaluate_refuses_bad_options_before_the_run(capsys, tmp_path, monkeypatch, argv, names):
    def no(*args, **kwargs):
        raise AssertionError("the benchmark ran before its options were checked")

    (tmp_path / "EMPTY").mkdir()
    (tmp_path / "FILE").write_text("")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("vrd_gym.benchmark.cli.evaluate", no)
    one_line_error(capsys, ["evaluate", "--policies", "passive-vrd", *argv], *names)


def test_an_interrupted_report_leaves_no_half_written_folder(tmp_path, monkeypatch):
    ev = evaluate([make_policy("passive-vrd")], [SUITE["nominal"]], episodes=1)
    out = tmp_path / "results"
    report = write_report(ev, out)
    first = {p.name: p.read_bytes() for p in out.iterdir()}
    assert report == out / "REPORT.md" and "results.json" in first

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report_module, "plot_drop_sweep", interrupted)  # after the CSV files
    with pytest.raises(KeyboardInterrupt):
        write_report(ev, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == first  # the old folder, intact
    with pytest.raises(KeyboardInterrupt):
        write_report(ev, tmp_path / "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]  # no new, no temporary


# =================================================================== the oracle's cache ==
@pytest.fixture(scope="module")
def cached_oracle(tmp_path_factory):
    folder = tmp_path_factory.mktemp("oracle-cache")
    p = LanderParams(gravity_m_s2=3.721)
    result = oracle_schedule(p, None, FAST, cache=folder)
    return folder, p, result, (folder / f"{result.key}.json").read_text()


def _truncated(text: str) -> str:
    d = json.loads(text)
    d["actions"] = d["actions"][:40]
    return json.dumps(d)


def _nan_action(text: str) -> str:
    return text.replace("[", "[NaN, ", 2).replace("[NaN, [NaN, ", "[[NaN, ", 1)


@pytest.mark.parametrize("corrupt", [
    lambda t: "[]", lambda t: "null", lambda t: "{}", lambda t: t[: len(t) // 2],
    lambda t: "", _truncated, _nan_action,
    lambda t: json.dumps({**json.loads(t), "key": "0" * 24}),
    lambda t: json.dumps({**json.loads(t), "episode_return": 0.0}),
    lambda t: json.dumps({**json.loads(t), "extra": 1}),
    lambda t: json.dumps({**json.loads(t), "params": {**json.loads(t)["params"],
                                                      "lander_mass_kg": 2.0}}),
], ids=["list", "null", "empty-object", "half", "empty", "truncated-schedule", "nan-action",
        "other-key", "wrong-return", "extra-field", "other-params"])
def test_a_wrong_cache_file_is_recomputed_and_rewritten(cached_oracle, corrupt):
    folder, p, first, text = cached_oracle
    path = folder / f"{first.key}.json"
    path.write_text(corrupt(text))
    again = oracle_schedule(p, None, FAST, cache=folder)
    assert not again.from_cache  # not used: optimised again
    assert again.episode_return == first.episode_return
    np.testing.assert_array_equal(again.actions, first.actions)
    reread = oracle_schedule(p, None, FAST, cache=folder)  # and the file is whole again
    assert reread.from_cache and reread.episode_return == first.episode_return
    assert [f.name for f in folder.iterdir()] == [path.name]  # no temporary left


def test_a_truncated_schedule_would_have_been_another_landing(cached_oracle, monkeypatch):
    folder, p, first, text = cached_oracle
    # replayed whole the schedule is the landing's return, exactly ...
    policy = OraclePolicy(FAST, cache=folder, progress=False)
    assert rollout(policy, EnvConfig(), params=p).returns[0] == first.episode_return
    # ... cut short (the last action held) it is another landing: that is what a truncated
    # cache file gave on every rerun
    cut = np.asarray(json.loads(_truncated(text))["actions"])
    wrong = rollout(cut[None, :], EnvConfig(), params=p).returns[0]
    assert wrong != first.episode_return
    # and a truncated file is not read: the optimiser runs again
    (folder / f"{first.key}.json").write_text(_truncated(text))
    calls = []
    real = oracle_optimiser._optimise
    monkeypatch.setattr(oracle_optimiser, "_optimise", lambda *a, **k: calls.append(1) or real(
        *a, **k))
    assert oracle_schedule(p, None, FAST, cache=folder).episode_return == first.episode_return
    assert calls == [1]


def test_the_oracle_command_checks_its_json_file_first(capsys, tmp_path, monkeypatch):
    def no(*args, **kwargs):
        raise AssertionError("optimised before checking --json")

    (tmp_path / "FILE").write_text("")
    monkeypatch.setattr(benchmark_runner, "oracle_schedules", no)
    monkeypatch.setattr("vrd_gym.benchmark.cli.oracle_suite", no)
    one_line_error(capsys, ["oracle", "--suite", "nominal", "--json",
                            str(tmp_path / "FILE" / "x.json")], "--json", "is a file")


# ============================================================== files, atomically ==
def test_atomic_files_and_folders(tmp_path):
    f = tmp_path / "a" / "b.json"
    atomic_write_text(f, "one")
    atomic_write_text(f, "two")
    assert f.read_text() == "two" and os.listdir(f.parent) == ["b.json"]
    out = tmp_path / "results"
    with atomic_folder(out) as tmp:
        (tmp / "x.csv").write_text("1")
        assert not out.exists()  # nothing under the name until the end
    assert (out / "x.csv").read_text() == "1"
    with atomic_folder(out) as tmp:  # replaced whole
        (tmp / "y.csv").write_text("2")
    assert os.listdir(out) == ["y.csv"] and sorted(os.listdir(tmp_path)) == ["a", "results"]
    mode = os.stat(out).st_mode & 0o777
    assert mode & 0o755 == 0o755 or mode == 0o777 & ~_umask()
    with pytest.raises(ValueError, match="--out: .* exists and is not a folder"):
        check_writable_folder(f, "--out")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask

"""The paper reproduction (experiments.reproduce): its --quick run end to end, and its pieces."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from experiments import paper_values as PV
from experiments import reproduce as R
from experiments.reproduce import calibration, fig6, fit, rollouts, runner, style, table4
from experiments.reproduce.context import Context, Progress, Settings

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
ROW_KEYS = {"config", "damped", "lambda1", "lambda2", "fit_error", "peak_deceleration",
            "eta_E_eff", "rebound_height", "paper"}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.reproduce", "--quick", "--json", "--no-progress",
         "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return out, json.loads(proc.stdout), proc


def test_quick_run_runs_every_section(quick_run):
    _, result, _ = quick_run
    assert result["settings"]["quick"] is True
    assert result["sections"] == list(R.SECTIONS)
    assert list(result["section_times_s"]) == list(R.SECTIONS)


#: Per section: its report heading, its results.json key and the prefix of its files.
SECTION_OUTPUTS = {
    "table2": ("## Table 2", "table2", "table2"),
    "table4": ("## Table 4", "table4", "table4"),
    "fig6": ("## Figure 6", "fig6", "fig6_"),
    "fig8": ("## Figure 8", "fig8", "fig8_"),
    "fig9": ("## Figure 9", "fig9", "fig9_"),
    "fig10": ("## Figure 10", "fig10", "fig10_"),
    "fig11": ("## Figure 11", "fig11", "fig11_"),
    "fig12": ("## Figure 12", "fig12", "fig12_"),
    "optimisation": ("## The design optimisation", "optimisation", "optimisation"),
    "calibration": ("## Calibration", "calibration", "calibration_"),
    "rollouts": ("## Policy rollouts", "rollouts", "rollouts_"),
}


def test_every_section_is_checked():
    assert set(SECTION_OUTPUTS) == set(R.SECTIONS) == set(runner.SECTION_FUNCS)


@pytest.mark.parametrize("name", list(SECTION_OUTPUTS))
def test_section_smoke(quick_run, name):
    """Each section of the quick run wrote its Markdown, its JSON entry and its files."""
    out, result, _ = quick_run
    heading, key, prefix = SECTION_OUTPUTS[name]
    assert heading in (out / "REPORT.md").read_text()
    assert result[key], key
    mine = [f for f in result["files"] if f.startswith(prefix)]
    assert mine, name
    for f in mine:
        assert (out / f).stat().st_size > 0, f


def test_section_reads_compute_plot_describe(tmp_path):
    """A section module's three steps run on their own: compute returns data, plot writes the
    figure, describe turns the data into the report's Markdown."""
    ctx = Context(Settings.coarse(), tmp_path, Progress(False))
    data = fig6.compute(ctx)
    assert data["rows"] and data["design"].feasible
    name = fig6.plot(ctx, data)
    assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC and ctx.files == [name]
    text = fig6.describe(data, name)
    assert text.startswith("## Figure 6") and f"]({name})" in text
    assert ctx.report == {} and ctx.data == {}  # only section() records


def test_one_plot_style():
    plt = style.pyplot()
    for k, v in style.RC_PARAMS.items():
        assert plt.rcParams[k] == v, k


def test_only_runs_the_named_section(tmp_path):
    result = R.run(["fig6"], tmp_path, quick=True, progress=False)
    assert result["sections"] == ["fig6"]
    assert "fig6" in result and "table4" not in result
    text = (tmp_path / "REPORT.md").read_text()
    assert "## Figure 6" in text and "## Table 4" not in text


def test_json_is_one_object_on_stdout(quick_run):
    _, result, proc = quick_run
    assert proc.stdout.strip().count("\n") == 0
    assert isinstance(result, dict)


def test_table4_json_rows(quick_run):
    _, result, _ = quick_run
    rows = result["table4"]
    assert len(rows) == len(PV.TABLE4) + 1  # every printed row and the theoretical best
    for row in rows:
        assert ROW_KEYS <= set(row), set(row) ^ ROW_KEYS
        assert isinstance(row["damped"], bool)
        assert isinstance(row["paper"], dict) and row["paper"]
    keys = [r["key"] for r in rows]
    assert keys[:-1] == [r["key"] for r in PV.TABLE4]
    assert keys[-1] == "theoretical-best"
    by = {r["key"]: r for r in rows}
    for r in rows[:-1]:
        printed = next(p for p in PV.TABLE4 if p["key"] == r["key"])
        assert r["paper"]["peak_deceleration"] == printed["peak_deceleration"]
        assert r["paper"]["lambda1"] == printed["lambda1"]
        # the Eqs 35-36 fit reaches the paper's 1e-8 (the reference is fitted in H only)
        assert r["fit_error"] is not None and r["fit_error"] < 1e-8, r
        assert r["peak_deceleration"] > 0 and 0 < r["eta_E_eff"] <= 1.0
        assert r["lambda2"] == pytest.approx(r["drop_height_m"] + r["Y_d"])
        assert r["Y_d"] == pytest.approx(result["reference"]["Y_d_star"], rel=1e-8)
        assert r["E_d"] == pytest.approx(result["reference"]["E_d_star"], rel=1e-8)
    assert by["theoretical-best"]["paper"]["peak_deceleration"] == 29.27
    assert by["vrd-damped"]["fitted"] is False
    assert len(result["table4_eq27"]) == 5


def test_table2_reproduces_the_synthesis(quick_run):
    _, result, _ = quick_run
    rows = {r["quantity"]: r for r in result["table2"]["rows"]}
    for q in ("E_d", "F_y", "eta_E", "eta_E_eff"):
        assert rows[q]["within_2_percent"], rows[q]
    assert rows["eta_E"]["model"] == pytest.approx(0.44692, abs=5e-6)
    for r in rows.values():  # every number that does not reproduce names a reason
        assert r["within_2_percent"] or (r["reason_category"] and r["reason"])
    assert result["table2"]["parameters_match_table2"] is True


def test_every_miss_has_a_reason(quick_run):
    _, result, _ = quick_run
    cats = {R.REASON_PAPER, R.REASON_UNSTATED, R.REASON_MODEL}
    for c in result["comparisons"]:
        if c["deviation"] is not None and not c["within_2_percent"]:
            assert c["reason"], c
            assert set(c["reason_category"].split("; ")) <= cats, c


def test_files_written(quick_run):
    out, result, _ = quick_run
    for name in result["files"]:
        assert (out / name).is_file(), name
    pngs = [n for n in result["files"] if n.endswith(".png")]
    for fig in ("fig6", "fig8", "fig9", "fig10", "fig11", "fig12", "optimisation", "rollouts"):
        assert any(n.startswith(fig) for n in pngs), fig
    for name in pngs:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000, name
    with (out / "table4.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(PV.TABLE4) + 1
    assert {"config", "lambda1", "lambda2", "fit_error", "peak_deceleration", "paper_lambda1",
            "paper_peak_deceleration"} <= set(rows[0])
    with (out / "fig11_mass_gravity.csv").open() as fh:
        grid = list(csv.DictReader(fh))
    n_m, n_g = R.Settings.coarse().mass_gravity_shape
    assert len(grid) == n_m * n_g
    assert {"lander_mass_kg", "gravity_m_s2", "peak_deceleration", "infeasible"} <= set(grid[0])
    for name in ("table2.csv", "table4_eq27.csv", "fig11_stiffness_friction.csv",
                 "optimisation.csv", "rollouts_summary.csv"):
        assert (out / name).stat().st_size > 0, name


def test_report(quick_run):
    out, result, _ = quick_run
    text = (out / "REPORT.md").read_text()
    for heading in ("## How the paper is read", "## Table 2", "## Table 4", "## Figure 6",
                    "## Figure 8", "## Figure 9", "## Figure 10", "## Figure 11", "## Figure 12",
                    "## The design optimisation", "## Policy rollouts", "## Which numbers"):
        assert heading in text, heading
    for name in result["files"]:
        if name.endswith(".png") and not name.startswith("rollouts_maps"):
            assert f"]({name})" in text, name
    assert str(out) not in text  # no absolute path of the machine in the report
    assert not re.search(r"\bnan\b", text, flags=re.IGNORECASE)  # missing values print as —


def test_paper_values_are_the_printed_ones():
    assert PV.TABLE2_CHARACTERISTICS["eta_E"][0] == 0.44692
    assert [r["peak_deceleration"] for r in PV.TABLE4] == [
        59.80, 50.27, 44.59, 37.70, 130.07, 67.28, 100.40, 53.58, 31.09, 29.67, 29.31]
    assert R.Settings.table5_shapes() == ((301, 100), (100, 100))


def test_paper_self_checks_flag_the_leg_mass_rows():
    checks = {c["key"]: c for c in table4.paper_self_checks()}
    assert checks["linear-damped"]["consistent"]
    for k in ("vrd-leg-0.5", "vrd-leg-0.2", "vrd-leg-0.1"):
        assert not checks[k]["consistent"]


def test_rollouts_section(quick_run):
    out, result, _ = quick_run
    ro = result["rollouts"]
    names = ro["policies"]
    # the default set: baselines and heuristics (shipped agents when they load)
    assert list(R.DEFAULT_ROLLOUT_POLICIES) == names[:len(R.DEFAULT_ROLLOUT_POLICIES)]
    assert {"passive-vrd", "skyhook-ratchet"} <= set(names)
    n_scen = len(ro["scenarios"])
    assert len(ro["summary"]) == n_scen * len(names)
    s = R.Settings.coarse()
    shapes = {"mass_gravity": s.rollout_mass_gravity_shape,
              "stiffness_friction": s.rollout_ground_shape}
    n_points = sum(a * b for a, b in shapes.values())
    assert ro["episodes"] == (n_scen + n_points) * len(names)
    for gname, shape in shapes.items():
        assert ro["maps"][gname]["shape"] == list(shape)
        assert set(ro["maps"][gname]["policies"]) == set(names)
        with (out / f"rollouts_maps_{gname}.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == shape[0] * shape[1] * len(names)
        assert {"policy", "peak_over_best", "rebound_height", "bottomed_out", "crashed",
                "episode_return"} <= set(rows[0])
    by = {(r["scenario"], r["policy"]): r for r in ro["summary"]}
    nominal = ro["scenarios"][0]
    for name in names:
        r = by[(nominal, name)]
        assert r["peak_deceleration"] > 0 and r["peak_over_best"] > 0
        assert math.isfinite(r["rebound_height"]) and isinstance(r["crashed"], bool)
    # the ratchet engaged at the inversion point stops the passive VRD's rebound
    assert by[(nominal, "ratchet-at-inversion")]["rebound_height"] < \
        0.5 * by[(nominal, "passive-vrd")]["rebound_height"]
    for f in ro["files"]:
        assert f in result["files"]
    text = (out / "REPORT.md").read_text()
    section = text[text.index("## Policy rollouts"):text.index("## Which numbers")]
    for name in names:
        assert f"`{name}`" in section, name
    assert f"{len(names)} policies" in section
    for note in ro["notes"]:
        assert note in section


def test_rollouts_adapter_runs_one_landing():
    """The one function through which the section steps the environment."""
    (pol,), _ = R.rollout_policies("passive-vrd")
    landing = rollouts.run_landing(pol, {}, record=True)
    assert landing.info["peak_deceleration"] > 0
    assert landing.history is not None and landing.history["t"].ndim == 1
    assert {"t", "acc", "theta", "damping", "ratchet"} <= set(landing.history)
    assert rollouts.run_landing(pol, {}).history is None


def test_rollout_policies_by_name():
    pols, notes = R.rollout_policies("passive-linear,constant-force")
    assert [p.name for p in pols] == ["passive-linear", "constant-force"]
    assert [p.kind for p in pols] == ["passive", "heuristic"] and notes == []
    mine, _ = R.rollout_policies(["vrd_gym.policies.heuristics:RatchetAtInversion"])
    assert mine[0].name == "ratchet-at-inversion"
    with pytest.raises(ValueError, match="--policies: unknown policy 'no-such-policy'"):
        R.rollout_policies("passive-vrd,no-such-policy")


def test_bad_policy_fails_before_any_section(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        R.main(["--only", "table2,rollouts", "--policies", "no-such-policy", "--no-progress",
                "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "unknown policy" in capsys.readouterr().err
    assert not (tmp_path / "REPORT.md").exists()


# ------------------------------------------------------------------------ calibration ---
def test_calibration_section(quick_run):
    out, result, _ = quick_run
    cal = result["calibration"]
    keys = [r["key"] for r in PV.TABLE4]
    # the calibration's default model is the Table 4 section's model, fitted by the batched
    # Newton iteration instead of scipy's root finder: the same peaks and D
    t4 = {r["key"]: r for r in result["table4"]}
    for k in keys:
        row = cal["rows"]["default"][k]
        assert row["peak_deceleration"] == pytest.approx(t4[k]["peak_deceleration"], rel=1e-6), k
        assert row["D"] == pytest.approx(t4[k]["lambda2"], rel=1e-8), k
    # the defaults are in the first population, so no fit is worse than them
    obj = cal["objectives"]
    assert obj["fit (hinge)"] <= obj["default"] + 1e-12
    assert cal["best_reading"] in calibration.READINGS
    assert obj[f"fit ({cal['best_reading']})"] == min(obj[f"fit ({r})"]
                                                       for r in calibration.READINGS)
    # the values the sensitivity study finds inert are not fitted
    for r, sel in cal["selected"].items():
        assert "friction_tolerance" not in sel
        assert set(sel) == set(cal["fits"][r]["values"])
        for k, v in cal["fits"][r]["values"].items():
            u = next(x for x in calibration.UNSTATED if x.key == k)
            assert u.low - 1e-9 <= v <= u.high + 1e-9, (k, v)
    assert cal["paper_ranking"] == ["vrd-damped", "preloaded-damped", "zero-stiffness-damped",
                                    "linear-damped"]
    smp = cal["samples"]
    assert smp["n"] == R.Settings.coarse().calibration_samples
    assert smp["vrd_best"] <= smp["fitted"] <= smp["n"]
    with (out / "calibration_samples.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == smp["n"]
    with (out / "calibration_rows.csv").open() as fh:
        assert [r["key"] for r in csv.DictReader(fh)] == keys
    text = (out / "REPORT.md").read_text()
    section = text[text.index("## Calibration"):text.index("## Policy rollouts")]
    assert cal["answer"] in section
    assert f"best damped design in {smp['vrd_best']} " in section
    for f in cal["files"]:
        assert f"]({f})" in section


def test_calibration_values_and_objective():
    p = calibration.params_at({})
    assert p.leg_inertia_about_com_kgm2 == pytest.approx(
        R.context.BASE.leg_inertia_about_com_kgm2, rel=1e-14)  # kappa = 1/3 is the slender rod
    assert p.replace(leg_inertia_kgm2=None) == R.context.BASE
    with pytest.raises(ValueError, match="stroke_m"):
        calibration.params_at({"u": -10.0})  # Eq 5 has no solution below -9.1 deg
    ev = calibration.Evaluator(sim_dt=1e-4, window_s=0.25)
    with pytest.raises(ValueError, match="reading"):
        ev.table4([{}], readings=("none",))
    # a value outside the model is a candidate that cannot be fitted, not an error
    [bad, ok] = ev.table4([{"u": -10.0}, {}], calibration.DAMPED_KEYS)
    assert bad is None and calibration.objective(ok["hinge"], calibration.DAMPED_KEYS) < 10
    assert calibration.objective(None, calibration.KEYS) > 10
    assert calibration.objective({}, calibration.KEYS) == pytest.approx(11.0)


def test_batched_fit_agrees_with_the_scalar_fit(tmp_path):
    """fit_batch (the calibration's Newton iteration) and fit_row (scipy's root finder) find
    the same rows."""
    ctx = Context(Settings.coarse(), tmp_path, Progress(False))
    ref = fit.reference(ctx)
    specs = [s for s in fit.row_specs(ref, eq27=False) if s.key in ("linear-damped",
                                                                    "vrd-undamped")]
    problems = [fit.FitProblem(s.base, s.fit_field, ref["Y_d_star"], ref["E_d_star"],
                               s.lambda1_guess, ref["H_star"]) for s in specs]
    batch = fit.fit_batch(problems, sim_dt=ctx.settings.sim_dt,
                          duration_s=ctx.settings.fit_duration_s, tol=1e-10)
    for s, b in zip(specs, batch, strict=True):
        scalar = fit.fit_row(ctx, s, ref["Y_d_star"], ref["E_d_star"], ref["H_star"])
        assert b.error < 1e-10 and scalar["fit_error"] < 1e-10
        assert getattr(b.params, s.fit_field) == pytest.approx(scalar["x"][0], rel=1e-7)
        assert b.params.drop_height_m == pytest.approx(scalar["x"][1], rel=1e-7)
    # a row the drum cannot hold (its spring is too weak for the energy) fails cleanly
    weak = fit.FitProblem(specs[1].base.replace(spring_max_force_N=200.0), "design_foot_force_N",
                          ref["Y_d_star"], ref["E_d_star"], 11.3, ref["H_star"])
    [r] = fit.fit_batch([weak], sim_dt=ctx.settings.sim_dt, duration_s=0.25)
    assert r.params is None and r.error == math.inf

"""The 3D MuJoCo lander against the planar model (experiments/crossval_planar.py) on two landings.

MuJoCo is an optional extra: everything that needs it is skipped where it cannot be imported.
"""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the experiments package lives at the repository root
    sys.path.insert(0, str(ROOT))

from experiments import crossval_planar as cv  # noqa: E402
from vrd_gym.params_planar import PlanarLanderParams  # noqa: E402


@pytest.fixture
def mujoco():
    return pytest.importorskip("mujoco")


@pytest.mark.parametrize("params", [
    PlanarLanderParams(),
    PlanarLanderParams(hinge_radius_m=0.11, chassis_com_height_m=-0.02,
                       chassis_pitch_inertia_kgm2=4e-3, leg_axial_inertia_kgm2=3e-5).with_leg(
        leg_mass_kg=0.05, leg_mass_position=0.3, leg_inertia_kgm2=2e-4),
], ids=["defaults", "heavy-leg-low-com"])
def test_the_3d_model_restricted_to_symmetric_motions_is_the_planar_one(mujoco, params):
    check = cv.check_model(params, n_states=8)
    assert check["max_rel_mass_matrix_diff"] < 1e-13
    assert check["max_rel_bias_force_diff"] < 1e-13
    assert check["max_feet_position_diff_m"] < 1e-14
    assert check["max_rel_out_of_plane_bias"] < 1e-14  # the symmetric motions are invariant


@pytest.mark.parametrize("case", cv.quick_cases(), ids=lambda c: c.label())
def test_two_landings_agree_and_stay_in_the_plane(mujoco, case):
    r = cv.compare_case(case, duration_s=0.15)
    assert r.flags_agree
    assert r.max_rel_traj_diff < cv.BOUND_TRAJECTORY, r.traj_diff
    assert r.max_rel_metric_diff < cv.BOUND_METRIC, (r.worst_metric, r.metric_diff)
    assert r.max_out_of_plane < cv.BOUND_OUT_OF_PLANE, r.out_of_plane
    # the same scheme on both sides: only rounding separates them
    assert r.max_rel_traj_diff < 1e-9 and r.max_rel_metric_diff < 1e-9


def test_json_output_is_one_object(mujoco, tmp_path, capsys, monkeypatch):
    first = cv.quick_cases()[:1]
    monkeypatch.setattr(cv, "quick_cases", lambda: first)
    rc = cv.main(["--json", "--quick", "--duration", "0.05", "--out", str(tmp_path)])
    payload = json.loads(capsys.readouterr().out)
    assert rc == 0 and len(payload["cases"]) == 1
    for key in ("max_rel_traj_diff", "max_rel_metric_diff", "max_out_of_plane", "passed"):
        assert key in payload["cases"][0]
    assert (tmp_path / "crossval_planar.json").stat().st_size > 0


def test_missing_mujoco_gives_a_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` fail
    with pytest.raises(ImportError, match=r"vrd-gym\[mujoco\]"):
        cv.import_mujoco()
    assert cv.main(["--quick"]) == 2
    assert "vrd-gym[mujoco]" in capsys.readouterr().err

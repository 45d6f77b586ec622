"""The MuJoCo cross-validation (experiments/crossval_mujoco.py) holds its bounds on two drops.

MuJoCo is an optional extra: everything that needs it is skipped where it cannot be imported.
"""

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the experiments package lives at the repository root
    sys.path.insert(0, str(ROOT))

from experiments import crossval_mujoco as cv  # noqa: E402
from vrd_gym.params import LanderParams  # noqa: E402

DURATION_S = 0.25  # touchdown, the stroke, the inversion and the liftoff of both drops


@pytest.fixture
def mujoco():
    return pytest.importorskip("mujoco")


@pytest.mark.parametrize(
    "params",
    [LanderParams(), LanderParams(leg_mass_kg=0.05, leg_mass_position=0.3, leg_inertia_kgm2=2e-4)],
    ids=["table2", "heavy-leg"],
)
@pytest.mark.optional
def test_mujoco_model_matches_the_hand_derived_one(mujoco, params):
    check = cv.check_model(params, n_states=16)
    assert check["max_foot_position_diff_m"] < 1e-12
    for key in ("max_rel_foot_jacobian_diff", "max_rel_mass_matrix_diff",
                "max_rel_bias_force_diff", "touchdown_free_fall_rel_diff"):
        assert check[key] < 1e-12, (key, check[key])


@pytest.mark.optional
@pytest.mark.parametrize("case", cv.quick_cases(), ids=lambda c: c.label())
def test_two_drops_within_the_bounds(mujoco, case):
    results = cv.compare_case(case, dt=1e-5, duration_s=DURATION_S, schemes=cv.DAMPING_SCHEMES)
    for scheme, r in results.items():
        assert r.flags_agree, scheme
        assert r.max_rel_traj_diff < cv.BOUND_TRAJECTORY, (scheme, r.traj_diff)
        assert r.max_rel_metric_diff < cv.BOUND_METRIC, (scheme, r.worst_metric, r.metric_diff)
    # with the kernel's damping scheme only rounding separates the engines
    implicit = results["implicit"]
    assert implicit.max_rel_traj_diff < 1e-9
    assert implicit.max_rel_metric_diff < 1e-9
    assert implicit.ours.inverted and implicit.ours.lifted_off


@pytest.mark.optional
def test_json_output_is_one_object(mujoco, tmp_path, capsys):
    rc = cv.main(["--json", "--quick", "--damping", "implicit", "--duration", "0.12",
                  "--out", str(tmp_path)])
    out = capsys.readouterr().out
    payload = json.loads(out)  # exactly one JSON object and nothing else
    assert rc == 0
    assert len(payload["cases"]) == 2
    for row in payload["cases"]:
        for key in ("spring", "damped", "friction", "ratchet", "max_rel_traj_diff",
                    "max_rel_metric_diff"):
            assert key in row
    assert (tmp_path / "crossval_mujoco.png").stat().st_size > 0


def test_missing_mujoco_gives_a_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` fail
    with pytest.raises(ImportError, match=r"vrd-gym\[mujoco\]"):
        cv.import_mujoco()
    assert cv.main(["--quick"]) == 2
    assert "vrd-gym[mujoco]" in capsys.readouterr().err

"""Smoke test of the landing-stability envelope (experiments/stability_envelope.py)."""

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the experiments package lives at the repository root
    sys.path.insert(0, str(ROOT))

from experiments import stability_envelope as se  # noqa: E402
from vrd_gym.params_planar import PlanarLanderParams  # noqa: E402


def test_envelope_core_takes_a_policy():
    grid = se.Grid.regular(3, 3, 3, max_slope=10.0, max_velocity=0.5, max_pitch=5.0)
    base = PlanarLanderParams().with_leg(drop_height_m=0.2, ground_friction=0.3)
    design = se.Design("passive-linear", {"spring_model": "linear"})
    calls = []

    def policy(batch, ratchet):  # a policy-like factory: controls every control step
        damping = np.full((batch.n, 2), 0.05)
        held = np.ones((batch.n, 2), dtype=bool)

        def act(_batch, t):
            calls.append(t)
            return damping, held

        return act

    result = se.envelope([design], grid, base, policy=policy, duration_s=0.05)
    assert len(result.rows) == 2 * 3 * 3
    assert calls[0] == 0.0 and len(calls) == 50
    assert {r["chart"] for r in result.rows} == set(se.CHARTS)
    safe = result.safe("passive-linear", "pitch", grid)
    assert safe.shape == (3, 3) and safe.dtype == bool
    bnd = se.boundary(result, grid)
    assert len(bnd) == 2 * 3
    for row in bnd:
        assert (row["low"] is None) == (row["high"] is None)
        if row["low"] is not None:
            assert row["low"] <= 0.0 <= row["high"]


def test_envelope_command_writes_data_figure_and_cache(tmp_path, capsys):
    argv = ["--json", "--grid", "3", "--designs", "passive-vrd", "--duration", "0.1",
            "--out", str(tmp_path)]
    assert se.main(argv) == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload["safe_fraction"]) == {"passive-vrd"}
    assert len(payload["boundary"]) == 2 * 3
    for name in ("envelope_landings.csv", "envelope_boundary.csv", "envelope.json",
                 "envelope.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1
    assert se.main(argv) == 0  # the second run reads the cache
    assert json.loads(capsys.readouterr().out)["boundary"] == payload["boundary"]
    assert se.main(["--designs", "passive-nothing", "--out", str(tmp_path)]) == 2
    assert "passive-nothing" in capsys.readouterr().err

"""Smoke test of the planar step-size study (experiments.convergence_planar --quick)."""

from __future__ import annotations

import json

import numpy as np

from experiments.convergence_planar import main


def test_the_quick_study_converges_towards_the_reference(capsys):
    """Two touchdowns of the VRD leg at three halving steps, 20 ms after touchdown: every figure
    is finite, the errors against the scipy reference shrink as the step halves, and the default
    step lies within the issue's 0.2 % bound on the peak deceleration."""
    assert main(["--quick", "--duration", "0.02", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["rows"]
    assert {r["touchdown"] for r in rows} and len({r["sim_dt"] for r in rows}) == 3
    for touchdown in {r["touchdown"] for r in rows}:
        at = sorted((r for r in rows if r["touchdown"] == touchdown), key=lambda r: r["sim_dt"])
        for r in at:
            assert np.isfinite([r["peak_deceleration"], r["Y_d"], r["energy_error_relative"],
                                r["peak_error_vs_reference"]]).all()
        finest, coarsest = at[0], at[-1]
        assert finest["position_error_vs_reference"] < coarsest["position_error_vs_reference"]
        assert finest["energy_error_relative"] < coarsest["energy_error_relative"]
        default = [r for r in at if r["sim_dt"] == out["default_sim_dt"]]
        assert default and default[0]["peak_error_vs_reference"] < 2e-3

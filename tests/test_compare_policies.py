"""Smoke test of experiments.compare_policies (two policies on the same landings)."""

from __future__ import annotations

import json
import math

import pytest

from experiments.compare_policies import compare_two, main


def test_two_planar_laws_on_two_landings():
    (row,) = compare_two("planar-constant-force-locked", "planar-constant-force",
                         groups="lunar", episodes=2)
    assert row["landings"] == 2 and row["group"] == "lunar"
    assert row["ci_low"] <= row["difference"] <= row["ci_high"]
    assert all(math.isfinite(row[k]) for k in ("a_return", "b_return", "difference"))
    assert row["verdict"] in ("beats", "level with", "loses to")
    with pytest.raises(ValueError, match="the same policy"):
        compare_two("planar-levelling", "planar-levelling")


def test_the_command_line(capsys):
    assert main(["constant-force", "ratchet-at-inversion", "--env", "vrd", "--suite",
                 "nominal", "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["landings"] == 1 and row["a"] == "constant-force"
    with pytest.raises(SystemExit):
        main(["constant-force", "ratchet-at-inversion", "--episodes", "0"])

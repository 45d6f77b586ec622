"""Smoke test of the generalisation study (experiments.generalisation) on two landings."""

from __future__ import annotations

import json

import pytest

from experiments.generalisation import condition_groups, main


def test_the_slower_damper_condition_sets_the_lag_and_the_table5_draws():
    (group,) = condition_groups(["slower-damper"])
    (scenario,) = group.scenarios
    assert scenario.config.damper_time_constant == pytest.approx(0.02)
    assert scenario.randomised  # the Table 5 ranges are drawn
    with pytest.raises(ValueError, match="unknown"):
        condition_groups(["no-such-condition"])


@pytest.mark.slow
def test_the_study_writes_its_table_on_two_landings(tmp_path):
    code = main(["--policies", "constant-force,ratchet-at-inversion,constant-force-linear",
                 "--episodes", "2", "--conditions", "slower-damper,heavier",
                 "--out", str(tmp_path)])
    assert code == 0
    table = (tmp_path / "generalisation.md").read_text()
    assert "slower-damper" in table and "heavier" in table
    data = json.loads((tmp_path / "generalisation.json").read_text())
    assert data

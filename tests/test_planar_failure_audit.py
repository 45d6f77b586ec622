"""Smoke test of the planar failure audit (experiments.planar_failure_audit) on two landings."""

from __future__ import annotations

import re

import pytest

from experiments.planar_failure_audit import main


@pytest.mark.slow
def test_the_audit_counts_failures_of_every_variant(capsys):
    assert main(["--landings", "2", "--ablation-landings", "2"]) == 0
    out = capsys.readouterr().out
    runs = re.findall(r"failed\s+(\d+)/2, tipped\s+(\d+), of which past 90 deg and crashed\s+(\d+)",
                      out)
    assert len(runs) == 4  # two domains, passive and ratchets
    for failed, tipped, real in runs:
        assert int(real) <= int(tipped) <= int(failed) <= 2
    variants = re.findall(r"failed passive\s+(\d+)/2, ratchets\s+(\d+)/2", out)
    assert len(variants) == 16  # two domains, eight variants
    window = re.findall(r"slope\s+([+-]\d+\.\d) deg: (.*)", out)
    assert len(window) == 5
    zero = dict(window)["+0.0"]
    assert zero.startswith("0.10 ok")  # the level touchdown strokes on a slippery foot
    with pytest.raises(SystemExit):
        main(["--landings", "0"])

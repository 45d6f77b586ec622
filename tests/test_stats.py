"""The benchmark's statistics: paired bootstrap intervals, the verdicts, the normalised score;
and the registry of policy names."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from vrd_gym.benchmark.stats import (
    iqm,
    iqm_interval,
    iqm_of_runs,
    normalised_score,
    paired_difference,
    verdict,
)
from vrd_gym.policies import (
    POLICY_GROUPS,
    REGISTRY,
    Policy,
    make_policy,
    policy_names,
    register,
    resolve_policies,
)


def test_the_paired_interval_covers_a_known_difference_and_pairs_the_episodes():
    rng = np.random.default_rng(1)
    landing = rng.normal(-8.0, 5.0, 400)  # the landings' difficulty, shared by both policies
    a = landing + 0.3 + rng.normal(0.0, 0.2, 400)
    b = landing
    diff, lo, hi = paired_difference(a, b)
    assert diff == pytest.approx(np.mean(a - b), rel=1e-12)
    assert lo < 0.3 < hi and hi - lo < 0.1  # the pairing removes the landings' spread
    # unpaired, the same numbers could not tell the two apart: the landings' spread dominates
    welch = sps.ttest_ind(a, b, equal_var=False)
    assert welch.pvalue > 0.05
    assert verdict(lo, hi) == "beats"
    # seeded: the same interval every time
    assert paired_difference(a, b) == (diff, lo, hi)
    # the interval of b - a is the mirror image
    d2, lo2, hi2 = paired_difference(b, a)
    assert d2 == -diff and lo2 == pytest.approx(-hi, abs=0.01) and hi2 == pytest.approx(-lo,
                                                                                      abs=0.01)


def test_the_verdicts_follow_the_interval():
    rng = np.random.default_rng(2)
    x = rng.normal(0.0, 1.0, 60)
    assert verdict(*paired_difference(x + 0.02, x + rng.normal(0.0, 1.0, 60))[1:]) == \
        "level with"
    assert verdict(*paired_difference(x - 2.0, x)[1:]) == "loses to"
    assert verdict(0.1, 0.2) == "beats" and verdict(-0.2, -0.1) == "loses to"
    assert verdict(-0.1, 0.1) == "level with" and verdict(math.nan, math.nan) == "level with"
    # no spread: the interval is the point; one episode: no interval
    assert paired_difference([1.0, 2.0], [0.5, 1.5]) == (0.5, 0.5, 0.5)
    d, lo, hi = paired_difference([1.0], [0.0])
    assert d == 1.0 and math.isnan(lo) and math.isnan(hi)
    with pytest.raises(ValueError, match="equal-length"):
        paired_difference([1.0, 2.0], [1.0])


def test_the_interquartile_mean_and_its_interval():
    # the middle half of 8 runs: the 3rd to 6th values; one failed seed does not move it
    runs = [-9.0, -8.8, -8.7, -8.6, -8.5, -8.4, -8.3, -30.0]
    assert iqm(runs) == pytest.approx(np.mean([-8.8, -8.7, -8.6, -8.5]), rel=1e-12)
    assert iqm([1.0, 2.0, 6.0]) == 3.0  # fewer than four: nothing is cut
    assert math.isnan(iqm([]))
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 1.0, 40)
    value, lo, hi = iqm_interval(x)
    assert value == iqm(x) and lo < value < hi and lo < 2.0 < hi
    assert iqm_interval(x) == (value, lo, hi)  # seeded
    one = iqm_interval([4.0])
    assert one[0] == 4.0 and math.isnan(one[1]) and math.isnan(one[2])
    assert iqm_interval([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="vector"):
        iqm(np.zeros((2, 2)))


def test_the_normalised_score_is_zero_for_the_passive_design_and_one_for_the_oracle():
    rng = np.random.default_rng(3)
    passive = rng.normal(-9.0, 3.0, 50)
    oracle = passive + 4.0 + rng.normal(0.0, 0.5, 50)
    policy = passive + 3.0 + rng.normal(0.0, 0.5, 50)
    assert normalised_score(passive, passive, oracle)[0] == 0.0
    assert normalised_score(oracle, passive, oracle)[0] == 1.0
    score, lo, hi = normalised_score(policy, passive, oracle)
    assert score == pytest.approx((policy.mean() - passive.mean())
                                  / (oracle.mean() - passive.mean()), rel=1e-12)
    assert 0.6 < lo < score < hi < 0.9  # about 3 / 4
    # an oracle no better than the passive design leaves the score undefined
    assert math.isnan(normalised_score(policy, passive, passive)[0])
    with pytest.raises(ValueError, match="paired"):
        normalised_score(policy, passive, oracle[:10])


def test_the_interquartile_mean_of_runs_with_its_interval_over_the_landings():
    rng = np.random.default_rng(2)
    landing = rng.normal(-8.0, 5.0, 300)
    # five runs: four near +0.2 over the reference, one broken run far below
    runs = [landing + 0.2 + rng.normal(0.0, 0.1, 300) for _ in range(4)] + [landing - 3.0]
    value, lo, hi = iqm_of_runs(runs, landing)
    means = sorted(float(np.mean(r - landing)) for r in runs)
    assert value == pytest.approx(np.mean(means[1:4]), rel=1e-12)  # the broken run is cut
    assert lo < value < hi and lo > 0.1 and hi < 0.3  # paired: the landings' spread is gone
    assert iqm_of_runs(runs, landing) == (value, lo, hi)  # seeded
    assert iqm_of_runs([landing], landing)[0] == 0.0
    with pytest.raises(ValueError, match="same landings"):
        iqm_of_runs([landing[:10]], landing)


def test_the_registry_names_groups_and_entry_points():
    assert policy_names("baselines")[0] == "passive-vrd" and len(policy_names("baselines")) == 9
    assert "oracle" in policy_names("oracles") and "oracle" not in policy_names("heuristics")
    assert all(":" in spec.entry_point for spec in REGISTRY.values())
    assert set(POLICY_GROUPS) >= {"all", "baselines", "heuristics", "agents", "oracles"}
    spec = register("test-stiff-skyhook", "vrd_gym.policies.heuristics:Skyhook",
                    group="heuristics", c_sky=9.0)
    try:
        made = make_policy("test-stiff-skyhook")
        assert isinstance(made, Policy) and made.name == "test-stiff-skyhook"
        assert made.c_sky == 9.0 and spec.kwargs["c_sky"] == 9.0
        assert "test-stiff-skyhook" in [p.name for p in resolve_policies("heuristics", None)]
    finally:
        del REGISTRY["test-stiff-skyhook"]
    with pytest.raises(ValueError, match="group"):
        register("x", "a:b", group="misc")
    with pytest.raises(ValueError, match="module:attr"):
        register("x", "no_colon", group="heuristics")
    with pytest.raises(ValueError, match="group name"):
        register("all", "a:b", group="heuristics")
    register("test-broken", "vrd_gym.policies.heuristics:Nope", group="heuristics")
    try:
        with pytest.raises(ValueError, match="cannot import policy"):
            make_policy("test-broken")
    finally:
        del REGISTRY["test-broken"]

"""The benchmark's statistics: per-episode records, their summary, paired bootstrap intervals and
the normalised score.

Every comparison of two policies is over the same landings (the same seeds): a difference of
returns is the mean of the per-episode differences, with a 95 % confidence interval from
``scipy.stats.bootstrap`` resampling the per-episode differences (paired resampling, BCa,
seeded, :data:`N_RESAMPLES` resamples). A statement reads "beats" only where the interval
excludes zero on the positive side, "loses to" where it does on the negative side, and "level
with" where it holds zero (:func:`verdict`).

The normalised score of a policy on a group (like Atari's human-normalised score) is 0 for the
passive design of the policy's own leg and 1 for the oracle of that leg, on the same landings::

    score = (mean R_policy - mean R_passive) / (mean R_oracle - mean R_passive)

over the episodes all three ran (the oracle's: the first ones of a randomised case).

The interquartile mean (:func:`iqm`, :func:`iqm_interval`) summarises independent runs (the
seeds of a training sweep): the mean of the middle half of the values (``scipy.stats.
trim_mean`` cutting a quarter at each end), robust to one lucky or failed seed, with a
bootstrap interval over the runs.

:func:`iqm_of_runs` is the same IQM over the runs of each run's mean on the same landings (minus
a reference's, paired), with its bootstrap interval over the landings instead (every run and the
reference on the same landings): the landings' sampling spread of the IQM, for a handful of runs
too few to resample themselves.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats as sps

from ..envs import EnvConfig
from ..physics.planar_metrics import SETTLE_HOLD_S

__all__ = [
    "BOOTSTRAP_SEED",
    "CONFIDENCE",
    "EPISODE_FIELDS",
    "METRICS",
    "N_RESAMPLES",
    "episode_records",
    "iqm",
    "iqm_interval",
    "iqm_of_runs",
    "normalised_score",
    "paired_difference",
    "planar_episode_records",
    "return_gap",
    "summarise",
    "verdict",
]

#: The interval's confidence level, resamples and seed.
CONFIDENCE = 0.95
N_RESAMPLES = 9999
BOOTSTRAP_SEED = 0

#: The per-episode quantities of the records (float arrays; flags as 0/1).
EPISODE_FIELDS: tuple[str, ...] = (
    "return", "peak_over_best", "peak_deceleration", "eta_E_eff", "rebound_height",
    "bottomed_out", "crashed", "settled", "settle_time", "friction_locked",
)

#: The metrics of a result (keys of ``Result.metrics``), with a label and a unit for reports.
METRICS: dict[str, tuple[str, str]] = {
    "return_mean": ("return", ""),
    "return_std": ("return, std", ""),
    "return_gap_to_oracle": ("return - oracle's, same episodes", ""),
    "peak_over_best_mean": ("peak / best", ""),
    "peak_over_best_std": ("peak / best, std", ""),
    "peak_deceleration_mean": ("peak deceleration", "m/s^2"),
    "eta_E_eff_mean": ("eta_E,eff", ""),
    "eta_E_eff_std": ("eta_E,eff, std", ""),
    "rebound_height_mean": ("rebound height", "m"),
    "rebound_height_std": ("rebound height, std", "m"),
    "bottom_out_rate": ("bottom-out rate", ""),
    "crash_rate": ("crash rate", ""),
    "settled_rate": ("settled rate", ""),
    "settle_time_mean": ("settling time", "s"),
    "settle_time_std": ("settling time, std", "s"),
    # landings whose foot friction held the leg (the env's info friction_locked): the model's,
    # the same for every policy, reported apart so that they are not read as its failures
    "friction_locked_rate": ("friction-locked rate", ""),
}


def episode_records(infos: Sequence[Mapping[str, Any]],
                    config: EnvConfig) -> dict[str, np.ndarray]:
    """The per-episode quantities (:data:`EPISODE_FIELDS`) of a case's last-step infos.

    ``settle_time`` [s since touchdown]: a settled episode ends ``config.settle_time`` after
    its settling instant; one that never settles counts as the time limit
    (``config.time_limit_s``), so a mean over it is a lower bound where the settled rate is
    below 1. ``friction_locked`` (0/1): the foot stuck by friction and the leg could not
    compress (the environment's info of that name): such a landing bounces on the ground spring
    whatever the policy does (docs/model.md §10); the reports count these apart.
    """
    return _records(infos, crashed="crashed", settle_hold_s=config.settle_time,
                    time_limit_s=config.time_limit_s,
                    friction_locked=_field(infos, "friction_locked"))


def planar_episode_records(infos: Sequence[Mapping[str, Any]],
                           config: Any) -> dict[str, np.ndarray]:
    """The per-episode quantities (:data:`EPISODE_FIELDS`) of a planar case's last-step infos
    (``vrd_gym/VRDPlanarLander-v0``): the same keys, read from the planar metrics.
    ``crashed`` is the planar info's ``failed`` (tipped over, a chassis corner on the ground, or
    departed: the failures its return's ``w_fail`` counts), so the tables' crash rate is the
    failure rate; ``settle_time`` [s since the first contact] is the episode's length less the
    settle hold for a settled landing, the time limit for one that never settles;
    ``friction_locked`` is 0 (the planar model has no such lock)."""
    return _records(infos, crashed="failed", settle_hold_s=SETTLE_HOLD_S,
                    time_limit_s=config.time_limit_s, friction_locked=np.zeros(len(infos)))


def _field(infos: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    """Info ``key`` of every episode, as floats."""
    return np.array([float(i[key]) for i in infos], dtype=np.float64)


def _records(infos: Sequence[Mapping[str, Any]], *, crashed: str, settle_hold_s: float,
             time_limit_s: float, friction_locked: np.ndarray) -> dict[str, np.ndarray]:
    """The records of both landers: ``crashed`` the info read as the crash flag, a settled
    episode's settle time its ``duration`` less ``settle_hold_s`` [s], an unsettled one's the
    time limit."""
    settled = _field(infos, "settled")
    return {
        "return": _field(infos, "episode_return"),
        "peak_over_best": _field(infos, "peak_over_best"),
        "peak_deceleration": _field(infos, "peak_deceleration"),
        "eta_E_eff": _field(infos, "eta_E_eff"),
        "rebound_height": _field(infos, "rebound_height"),
        "bottomed_out": _field(infos, "bottomed_out"),
        "crashed": _field(infos, crashed),
        "settled": settled,
        "settle_time": np.where(settled > 0, _field(infos, "duration") - settle_hold_s,
                                time_limit_s),
        "friction_locked": friction_locked,
    }


def summarise(records: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The benchmark's metrics (:data:`METRICS`) of a set of episodes' records (one case's or
    a group's, concatenated): means and standard deviations over the episodes, rates.
    ``eta_E_eff`` is averaged over the episodes that define it; ``return_gap_to_oracle`` is NaN
    here (the runner sets it where an oracle ran)."""
    n = len(records["return"])
    if n == 0:
        raise ValueError("summarise needs at least one episode")

    def mean_std(x: np.ndarray) -> tuple[float, float]:
        x = x[np.isfinite(x)]
        if x.size == 0:
            return math.nan, math.nan
        return float(x.mean()), float(x.std())

    out: dict[str, float] = {}
    for key in ("return", "peak_over_best", "eta_E_eff", "rebound_height", "settle_time"):
        out[f"{key}_mean"], out[f"{key}_std"] = mean_std(records[key])
    out["peak_deceleration_mean"] = mean_std(records["peak_deceleration"])[0]
    out["bottom_out_rate"] = float(records["bottomed_out"].mean())
    out["crash_rate"] = float(records["crashed"].mean())
    out["settled_rate"] = float(records["settled"].mean())
    out["friction_locked_rate"] = float(records["friction_locked"].mean())
    out["return_gap_to_oracle"] = math.nan
    return {k: out[k] for k in METRICS}


def _interval(samples: tuple[np.ndarray, ...], statistic: Any, value: float,
              seed: int) -> tuple[float, float]:
    """The BCa bootstrap interval of ``statistic`` over paired ``samples``; a point where the
    samples have no spread (every resample gives ``value``), NaN for fewer than 2 episodes."""
    n = samples[0].size
    if n < 2 or not math.isfinite(value):
        return math.nan, math.nan
    if all(np.ptp(s) == 0.0 for s in samples):
        return value, value
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        # a resample distribution too narrow for BCa's corrections (few episodes, ties): the
        # percentile interval instead
        warnings.simplefilter("ignore", sps.DegenerateDataWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        res = sps.bootstrap(samples, statistic, n_resamples=N_RESAMPLES, paired=True,
                            vectorized=True, confidence_level=CONFIDENCE, method="BCa",
                            rng=np.random.default_rng(seed))
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            res = sps.bootstrap(samples, statistic, n_resamples=N_RESAMPLES, paired=True,
                                vectorized=True, confidence_level=CONFIDENCE,
                                method="percentile", rng=np.random.default_rng(seed))
            lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return lo, hi


def paired_difference(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray,
                      seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """``mean(a - b)`` over paired episodes (``a[i]`` and ``b[i]`` the same landing) and its
    paired bootstrap 95 % interval: ``(difference, ci_low, ci_high)``."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1 or x.size == 0:
        raise ValueError(f"paired samples must be two equal-length vectors; got {x.shape} and "
                         f"{y.shape}")
    d = x - y
    diff = float(d.mean())
    lo, hi = _interval((d,), lambda s, axis: s.mean(axis=axis), diff, seed)
    return diff, lo, hi


def normalised_score(returns: Sequence[float] | np.ndarray,
                     passive: Sequence[float] | np.ndarray,
                     oracle: Sequence[float] | np.ndarray,
                     seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """The normalised score over paired episodes (0: the passive design's mean return, 1: the
    oracle's) and its paired bootstrap 95 % interval: ``(score, ci_low, ci_high)``; NaN where
    the oracle and the passive design score the same."""
    r, p, o = (np.asarray(v, dtype=np.float64) for v in (returns, passive, oracle))
    if not (r.shape == p.shape == o.shape) or r.ndim != 1 or r.size == 0:
        raise ValueError("the returns, the passive design's and the oracle's must be paired "
                         f"vectors of one length; got {r.shape}, {p.shape}, {o.shape}")

    def score(rr: np.ndarray, pp: np.ndarray, oo: np.ndarray, axis: int = -1) -> np.ndarray:
        base = pp.mean(axis=axis)
        span = oo.mean(axis=axis) - base
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.abs(span) > 1e-12, (rr.mean(axis=axis) - base) / span, np.nan)

    value = float(score(r, p, o))
    lo, hi = _interval((r, p, o), score, value, seed)
    return value, lo, hi


def iqm(values: Sequence[float] | np.ndarray) -> float:
    """The interquartile mean: the mean of the values left when a quarter is cut from each end
    (``scipy.stats.trim_mean(values, 0.25)``; fewer than four values keep them all); NaN for
    none."""
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"iqm needs a vector of values; got shape {x.shape}")
    return float(sps.trim_mean(x, 0.25)) if x.size else math.nan


def iqm_interval(values: Sequence[float] | np.ndarray,
                 seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """:func:`iqm` of independent runs and its bootstrap 95 % interval over the runs
    (resampling the runs, BCa, seeded): ``(iqm, ci_low, ci_high)``; the interval is NaN for
    fewer than two runs (and a point where the runs agree)."""
    x = np.asarray(values, dtype=np.float64)
    value = iqm(x)
    lo, hi = _interval((x,), lambda s, axis: sps.trim_mean(s, 0.25, axis=axis), value, seed)
    return value, lo, hi


def iqm_of_runs(runs: Sequence[Sequence[float] | np.ndarray],
                reference: Sequence[float] | np.ndarray | None = None,
                seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """The IQM over runs of each run's mean return on the same landings (``runs[k][i]``: run
    ``k`` on landing ``i``), minus the ``reference``'s mean on them if given (a paired
    difference), with the paired bootstrap 95 % interval over the landings:
    ``(value, ci_low, ci_high)``."""
    cols = [np.asarray(r, dtype=np.float64) for r in runs]
    if not cols:
        raise ValueError("iqm_of_runs needs at least one run")
    if reference is not None:
        ref = np.asarray(reference, dtype=np.float64)
        cols = [c - ref if c.shape == ref.shape else c for c in cols]
        if any(c.shape != ref.shape for c in cols):
            raise ValueError("every run and the reference must be on the same landings")
    n = cols[0].size
    if n == 0 or any(c.shape != (n,) for c in cols):
        raise ValueError("every run must be a vector of returns on the same landings; got "
                         f"shapes {[c.shape for c in cols]}")

    def statistic(*xs: np.ndarray, axis: int = -1) -> np.ndarray:
        return sps.trim_mean(np.stack([x.mean(axis=axis) for x in xs]), 0.25, axis=0)

    value = float(statistic(*cols))
    lo, hi = _interval(tuple(cols), statistic, value, seed)
    return value, lo, hi


def verdict(ci_low: float, ci_high: float) -> str:
    """``"beats"`` if the interval of a difference lies above zero, ``"loses to"`` if below,
    else ``"level with"`` (NaN bounds: level with)."""
    if ci_low > 0.0:
        return "beats"
    if ci_high < 0.0:
        return "loses to"
    return "level with"


def return_gap(returns: Sequence[float], oracle_returns: Sequence[float]) -> float:
    """The mean return gap to the oracle over the episodes both ran (the first
    ``min(len(returns), len(oracle_returns))``: the same seeds): ``mean(R - R_oracle)``, <= 0
    for any policy of the same actuators (up to the optimiser's reach)."""
    n = min(len(returns), len(oracle_returns))
    if n == 0:
        return math.nan
    return float(np.mean(np.asarray(returns[:n], float) - np.asarray(oracle_returns[:n], float)))

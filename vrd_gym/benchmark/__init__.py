"""The evaluation benchmark: every policy on one fixed, seeded scenario suite.

* :mod:`~vrd_gym.benchmark.suite`: the suites (one per environment) of scenario groups;
* :mod:`~vrd_gym.benchmark.runner`: :func:`evaluate`, every policy on every scenario (one
  :func:`~vrd_gym.policies.rollout` per case), the results as data (:class:`Evaluation`), and
  :func:`oracle_suite`, the oracle of every landing;
* :mod:`~vrd_gym.benchmark.stats`: the per-episode records, their summary (:data:`METRICS`),
  paired bootstrap intervals and the normalised score;
* :mod:`~vrd_gym.benchmark.report`: the table rendered to CSV, Markdown and the terminal, the
  comparisons and the statements generated from their intervals, the figures, JSON;
* :mod:`~vrd_gym.benchmark.backend`: where the independent tasks run (:class:`LocalBackend`,
  this process; :class:`RayBackend`, Ray tasks on a local Ray or a cluster), one
  ``map(fn, tasks)`` for the benchmark, the oracle's suite and the reproduction's maps, with
  the same results, bit for bit;
* :mod:`~vrd_gym.benchmark.cli`: ``vrd-gym evaluate`` and ``vrd-gym oracle``
  (``--backend ray [--address ADDR]``).

**Metrics** per policy and group: the mean and standard deviation of the return and of the peak
deceleration over the drop's best possible deceleration ``v^2 / (2 Y_available)`` (the
reward's normaliser), ``eta_E_eff`` (Eq 4 on the deceleration history), the rebound height
[m], the bottom-out and crash rates, the settling time [s since touchdown; an episode that does
not settle within the time limit counts as the limit] and the settled rate;
``return_gap_to_oracle``: the mean over the episodes both ran of the policy's return minus the
reference oracle's (NaN without it); and the normalised score (0: the passive design of the
policy's leg, 1: the oracle of that leg, on the same landings).

::

    from vrd_gym.benchmark import SUITE, evaluate, print_tables
    from vrd_gym.policies import resolve_policies

    ev = evaluate(resolve_policies("passive-vrd,constant-force,oracle", None),
                  [SUITE["table5"]], episodes=50)
    print_tables(ev)
"""

from .backend import BACKENDS, Backend, LocalBackend, RayBackend, make_backend
from .report import (
    against_best_heuristics,
    compare,
    headline_markdown,
    heuristics_markdown,
    markdown_tables,
    print_tables,
    to_json,
    write_csv,
    write_report,
)
from .runner import Case, Evaluation, Result, evaluate, oracle_suite
from .stats import (
    METRICS,
    episode_records,
    iqm,
    iqm_interval,
    iqm_of_runs,
    normalised_score,
    paired_difference,
    summarise,
    verdict,
)
from .suite import DEFAULT_EPISODES, SUITE, SUITES, Scenario, ScenarioGroup, Suite, resolve_suite

__all__ = [
    "BACKENDS",
    "DEFAULT_EPISODES",
    "METRICS",
    "SUITE",
    "SUITES",
    "Backend",
    "Case",
    "Evaluation",
    "LocalBackend",
    "RayBackend",
    "Result",
    "Scenario",
    "ScenarioGroup",
    "Suite",
    "against_best_heuristics",
    "compare",
    "episode_records",
    "evaluate",
    "headline_markdown",
    "heuristics_markdown",
    "iqm",
    "iqm_interval",
    "iqm_of_runs",
    "make_backend",
    "markdown_tables",
    "normalised_score",
    "oracle_suite",
    "paired_difference",
    "print_tables",
    "resolve_suite",
    "summarise",
    "to_json",
    "verdict",
    "write_csv",
    "write_report",
]

"""Reproduce the paper's physics results side by side with the paper.

Seriani, "A New Mechanism for Soft Landing in Robotic Space Exploration": Table 2 (the reference
design), Table 4 (the iso-energetic comparison of the springs, Eqs 34-36), Figures 6, 8, 9, 10,
11 and 12, and the design optimisation of Eqs 31-33. A further section (``rollouts``) runs the
environment's policies (passive baselines, heuristic controllers, shipped agents) and draws their
time histories and metric maps over the Table 5 grids.

Run::

    python -m experiments.reproduce                    # everything, into results/reproduction
    python -m experiments.reproduce --quick            # a coarse version in well under a minute
    python -m experiments.reproduce --only table4,fig11 --out some/dir
    python -m experiments.reproduce --json             # one JSON object on stdout
    python -m experiments.reproduce --sample-figures docs/figures   # the README's figures

Outputs (in ``--out``): PNG figures, CSV tables, ``REPORT.md`` (every number of the model beside
the paper's, with the deviation and, for each number that does not reproduce, the reason) and
``results.json`` (what ``--json`` prints). The paper's printed values come from
:mod:`experiments.paper_values`. Outside the ``calibration`` section nothing is fitted to them:
the fits are the paper's own (Eqs 35-36: lambda_1 and the drop height of every configuration,
so that its E_d and Y_d equal the reference's). The ``calibration`` section fits the values the
paper does not give, within stated ranges, to Table 4 and reports what that does to the
ranking of the designs; the model's defaults stay as they are.

Layout: one module per section (``table2``, ``table4``, ``fig6``, ``fig8``, ``fig9``, ``fig10``,
``fig11``, ``fig12``, ``optimisation``, ``calibration``, ``rollouts``), each reading top to
bottom as ``compute(ctx)`` (simulations, returns data), ``plot`` (data to a figure file),
``describe`` (data to the report's Markdown and the comparisons with the paper) and
``section(ctx)``, which runs the three and records the CSV and JSON outputs. They share
:mod:`.context` (settings, the run's context, the comparisons), :mod:`.fit` (the iso-energetic
fits of Eqs 35-36), :mod:`.style` (the plot style) and :mod:`.markdown` (numbers and tables);
:mod:`.report` assembles REPORT.md, :mod:`.runner` runs the sections and :mod:`.cli` is the
command line.

Policies for the ``rollouts`` section are named as the environment's evaluation takes them:
``--policies passive-vrd,skyhook-ratchet,ppo`` (baselines, heuristics, shipped agents of
``agents/pretrained``, model files, the groups ``all``, ``baselines``, ``heuristics``,
``agents``) or a policy of your own as ``module:attribute`` (a Policy or a zero-argument factory
of one). By default: :data:`DEFAULT_ROLLOUT_POLICIES` and every shipped agent (skipped, with a
note in the report, if stable-baselines3 or the agent files are missing).
"""

from __future__ import annotations

from .cli import SAMPLE_FIGURES, main
from .context import (
                      REASON_MODEL,
                      REASON_PAPER,
                      REASON_UNSTATED,
                      TOLERANCE,
                      Comparison,
                      Context,
                      Settings,
)
from .rollouts import DEFAULT_ROLLOUT_POLICIES, rollout_policies
from .runner import SECTIONS, run

__all__ = [
    "DEFAULT_ROLLOUT_POLICIES",
    "REASON_MODEL",
    "REASON_PAPER",
    "REASON_UNSTATED",
    "SAMPLE_FIGURES",
    "SECTIONS",
    "TOLERANCE",
    "Comparison",
    "Context",
    "Settings",
    "main",
    "rollout_policies",
    "run",
]

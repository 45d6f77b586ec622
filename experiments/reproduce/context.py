"""What every section shares: the run's settings, the comparisons with the paper and the context.

A section reads the :class:`Settings` from the :class:`Context`, runs its simulations through
it (``ctx.one``, ``ctx.metrics``; a map's many drops with ``fan_out=True``, as tasks of the
run's backend: this process, or Ray with ``--backend ray``), keeps computations other sections
reuse in ``ctx.cache``, registers each number it puts beside the paper's with ``ctx.compare``
and writes its files with ``ctx.save_fig`` and ``ctx.save_csv``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vrd_gym.benchmark.backend import Backend, LocalBackend
from vrd_gym.params import LanderParams
from vrd_gym.simulation import DEFAULT_SIM_DT, resolving_sim_dt, simulate_batch

from .. import paper_values as PV
from . import style

__all__ = [
    "BASE",
    "TASK_LANDINGS",
    "REASON_MODEL",
    "REASON_PAPER",
    "REASON_UNSTATED",
    "TOLERANCE",
    "Comparison",
    "Context",
    "Progress",
    "Settings",
    "dev",
    "write_csv",
]

#: Table 2 with the model's defaults for what the paper does not give.
BASE = LanderParams()

#: Landings of one task of a map (one compiled batch); a map of Table 5's resolution is some
#: seventy tasks. The results do not depend on it (each drop is its own row of the batch).
TASK_LANDINGS = 512

#: Relative deviation under which a number counts as reproduced.
TOLERANCE = 0.02

REASON_PAPER = "inconsistency of the paper"
REASON_UNSTATED = "unstated parameter"
REASON_MODEL = "real difference of the model"


# ============================================================================ settings ==
@dataclass(frozen=True)
class Settings:
    """Resolution of one run: ``Settings.full()`` the reproduction, ``coarse()`` the quick one."""

    quick: bool
    sim_dt: float
    fit_duration_s: float  # the fits only need the run up to the inversion point
    table_duration_s: float  # Table 4 rows (rebound included)
    history_duration_s: float  # Figures 9, 10, 12
    map_duration_s: float  # Figure 11
    mass_gravity_shape: tuple[int, int]  # (n_m, n_g) of Figure 11a
    ground_shape: tuple[int, int]  # (n_k, n_mu) of Figure 11b
    chunk: int
    de_popsize: int
    de_maxiter: int
    seed: int
    rollout_history_duration_s: float  # time window of the rollouts' time-history figure
    rollout_mass_gravity_shape: tuple[int, int]  # (n_m, n_g) of the rollouts' maps
    rollout_ground_shape: tuple[int, int]  # (n_k, n_mu) of the rollouts' maps
    calibration_popsize: int = 6  # differential evolution: population = popsize x values fitted
    calibration_maxiter: int = 15  # generations after the first
    calibration_polish: int = 150  # Nelder-Mead evaluations after differential evolution
    calibration_samples: int = 256  # Sobol points of the space of rankings
    calibration_margin_maxiter: int = 10  # generations of the search for the largest VRD margin
    calibration_window_s: float = 0.25  # simulated time of a calibration drop (past inversion)

    @staticmethod
    def table5_shapes() -> tuple[tuple[int, int], tuple[int, int]]:
        """Table 5's grid sizes (see :data:`experiments.paper_values.TABLE5_POINTS`)."""
        n = PV.TABLE5_POINTS
        for k, (lo, hi, inc) in PV.TABLE5.items():  # each count reproduces the printed increment
            if not abs((hi - lo) / (n[k] - 1) - inc) < 0.5 * 10 ** math.floor(math.log10(inc) - 1):
                raise RuntimeError(f"TABLE5_POINTS[{k!r}] does not reproduce the increment {inc}")
        return ((n["lander_mass_kg"], n["gravity_m_s2"]),
                (n["ground_stiffness_N_per_m"], n["ground_friction"]))

    @classmethod
    def full(cls, seed: int = 1) -> Settings:
        mg, gr = cls.table5_shapes()
        return cls(
            quick=False, sim_dt=DEFAULT_SIM_DT, fit_duration_s=0.4, table_duration_s=1.0,
            history_duration_s=0.3, map_duration_s=0.4, mass_gravity_shape=mg, ground_shape=gr,
            chunk=4096, de_popsize=10, de_maxiter=40, seed=seed,
            rollout_history_duration_s=0.5, rollout_mass_gravity_shape=(15, 12),
            rollout_ground_shape=(12, 12),
        )

    @classmethod
    def coarse(cls, seed: int = 1) -> Settings:
        return cls(
            quick=True, sim_dt=1e-4, fit_duration_s=0.3, table_duration_s=0.8,
            history_duration_s=0.25, map_duration_s=0.3, mass_gravity_shape=(16, 10),
            ground_shape=(10, 10), chunk=4096, de_popsize=4, de_maxiter=3, seed=seed,
            rollout_history_duration_s=0.4, rollout_mass_gravity_shape=(5, 4),
            rollout_ground_shape=(4, 4), calibration_popsize=1, calibration_maxiter=1,
            calibration_samples=8, calibration_margin_maxiter=1, calibration_polish=4,
        )


# ============================================================================ progress ==
class Progress:
    """A rich progress bar on stderr (or nothing when quiet)."""

    def __init__(self, enabled: bool):
        self._progress = None
        if enabled:
            # rich is an optional dependency (the plot extra): imported only when shown
            from rich.console import Console  # noqa: PLC0415
            from rich.progress import (  # noqa: PLC0415
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress  # noqa: PLC0415

            self._progress = RichProgress(
                TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TimeRemainingColumn(),
                console=Console(stderr=True), transient=False,
            )

    def __enter__(self) -> Progress:
        if self._progress is not None:
            self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()

    @contextmanager
    def task(self, description: str, total: float) -> Iterator[Callable[..., None]]:
        if self._progress is None:
            yield lambda n=1: None
            return
        progress = self._progress
        tid = progress.add_task(description, total=total)

        def advance(n: float = 1) -> None:
            progress.advance(tid, n)

        try:
            yield advance
        finally:
            progress.update(tid, completed=total)


# ========================================================================= comparisons ==
def dev(model: float | None, paper: float | None) -> float:
    """Relative deviation (model - paper) / |paper|; nan where undefined."""
    if model is None or paper is None:
        return math.nan
    model, paper = float(model), float(paper)
    if not (math.isfinite(model) and math.isfinite(paper)) or paper == 0.0:
        return math.nan
    return (model - paper) / abs(paper)


@dataclass
class Comparison:
    """One number of the paper beside the model's."""

    where: str
    quantity: str
    paper: float | None
    model: float | None
    unit: str = ""
    reason_category: str = ""
    reason: str = ""
    note: str = ""

    @property
    def deviation(self) -> float:
        return dev(self.model, self.paper)

    @property
    def reproduced(self) -> bool:
        d = self.deviation
        return bool(math.isfinite(d) and abs(d) <= TOLERANCE)

    def row(self) -> dict[str, Any]:
        return {
            "where": self.where, "quantity": self.quantity, "unit": self.unit,
            "paper": self.paper, "model": self.model, "deviation": self.deviation,
            "within_2_percent": self.reproduced,
            "reason_category": "" if self.reproduced else self.reason_category,
            "reason": "" if self.reproduced else self.reason, "note": self.note,
        }


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Rows of dicts as CSV, the union of their keys as the header (missing values empty)."""
    if not rows:
        path.write_text("")
        return
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def simulate_task(params: Sequence[LanderParams], sim_dt: float, duration_s: float) -> list:
    """One task of a map: ``simulate_batch`` of its drops (a module-level function, so that a
    Ray worker finds it by name)."""
    return simulate_batch(list(params), sim_dt=sim_dt, duration_s=duration_s)


# ============================================================================= context ==
@dataclass
class Context:
    """The state of one run, handed to every section."""

    settings: Settings
    out: Path
    progress: Progress
    policies: list[Any] = field(default_factory=list)  # the rollouts section's Policy objects
    policy_notes: list[str] = field(default_factory=list)  # agents skipped, and why
    report: dict[str, str] = field(default_factory=dict)  # section -> its Markdown
    data: dict[str, Any] = field(default_factory=dict)  # what results.json carries
    comparisons: list[Comparison] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    cache: dict[Any, Any] = field(default_factory=dict)  # computations sections share
    backend: Backend = field(default_factory=LocalBackend)  # where the maps' tasks run
    task_landings: int = TASK_LANDINGS  # landings of one task of a map

    def compare(self, *args: Any, **kwargs: Any) -> Comparison:
        c = Comparison(*args, **kwargs)
        self.comparisons.append(c)
        return c

    def save_fig(self, fig: Any, name: str) -> str:
        style.save(fig, self.out / name)
        self.files.append(name)
        return name

    def save_csv(self, name: str, rows: Sequence[dict[str, Any]]) -> str:
        write_csv(self.out / name, rows)
        self.files.append(name)
        return name

    # -- simulations ------------------------------------------------------------------------
    def metrics(self, params: Sequence[LanderParams], duration_s: float,
                advance: Callable[..., None] | None = None, *, fan_out: bool = False) -> list:
        """simulate_batch in chunks (one compiled call per chunk), each lander at the settings'
        step or the finer one its stiffest vibration needs (``resolving_sim_dt``). With
        ``fan_out`` the chunks are :attr:`task_landings` drops, each a task of the run's
        backend (the same results, whichever runs them)."""
        out: list = [None] * len(params)
        steps: dict[float, list[int]] = {}
        for i, p in enumerate(params):
            steps.setdefault(resolving_sim_dt(p, self.settings.sim_dt), []).append(i)
        k = self.task_landings if fan_out else self.settings.chunk
        chunks = [(dt, group[j:j + k]) for dt, group in steps.items()
                  for j in range(0, len(group), k)]
        if fan_out:
            tasks = [([params[i] for i in part], dt, duration_s) for dt, part in chunks]
            shown = [0]

            def progress(done: int, total: int) -> None:
                if advance is not None:
                    n = sum(len(part) for _dt, part in chunks[:done])  # about: tasks finish
                    advance(n - shown[0])  # in any order
                    shown[0] = n

            parts = self.backend.map(simulate_task, tasks, progress=progress)
            for (_dt, part), metrics in zip(chunks, parts, strict=True):
                for i, m in zip(part, metrics, strict=True):
                    out[i] = m
            return out
        for dt, part in chunks:
            for i, m in zip(part, simulate_batch([params[i] for i in part], sim_dt=dt,
                                                 duration_s=duration_s), strict=True):
                out[i] = m
            if advance is not None:
                advance(len(part))
        return out

    def one(self, p: LanderParams, duration_s: float | None = None):
        """One drop's metrics (``duration_s`` defaults to the fits' window)."""
        d = self.settings.fit_duration_s if duration_s is None else duration_s
        return simulate_batch([p], sim_dt=resolving_sim_dt(p, self.settings.sim_dt),
                              duration_s=d)[0]

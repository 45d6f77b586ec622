"""Simulation layer of the planar (3 d.o.f.) lander: a batch stepped by the compiled kernel, and
whole landings.

:class:`PlanarLanderBatch` is what an environment builds on: N independent three-legged landers,
each with its own :class:`~vrd_gym.params_planar.PlanarLanderParams`, advanced together by one
kernel call per control step with per-lander controls: the hinge damping of leg 1 and of legs
2-3 [N m s/rad] and their two ratchets. :func:`simulate_planar_landing` runs one landing and
returns its metrics and time history.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .params_planar import PlanarLanderParams
from .physics import planar_kernel as PK
from .physics.model import TableSet
from .physics.planar_metrics import (
    N_CONST,
    PlanarMetrics,
    landing_constants,
    metrics_array,
    metrics_from_row,
)
from .physics.planar_model import Touchdown, controls_row, initial_acc, pack_planar, touchdown
from .simulation import DEFAULT_DURATION_S, SimulationError

#: Default integrator step of the planar core [s], from its step-size study
#: (``python -m experiments.convergence_planar``, docs/planar_model.md §6).
DEFAULT_PLANAR_SIM_DT = 2e-5

__all__ = [
    "DEFAULT_DURATION_S",
    "DEFAULT_PLANAR_SIM_DT",
    "PlanarLanderBatch",
    "PlanarLandingResult",
    "simulate_planar_batch",
    "simulate_planar_landing",
]


def _check_sim_dt(sim_dt: float) -> float:
    if not (isinstance(sim_dt, (int, float)) and math.isfinite(sim_dt) and 0 < sim_dt <= 1e-2):
        raise ValueError(f"sim_dt = {sim_dt!r} is outside its valid range (0, 0.01] s")
    return float(sim_dt)


class PlanarLanderBatch:
    """N planar landers integrated together with a fixed step ``sim_dt`` [s].

    Each lander starts at its first foot contact (the fall is analytic, found exactly).
    :meth:`step` takes every lander's controls for the coming interval: ``damping`` (N, 2), the
    hinge damping of leg 1 and of each of legs 2-3 [N m s/rad]; ``ratchet`` (N, 2), whether the
    ratchet of leg 1 / of legs 2-3 is engaged. ``controls`` holds the last ones in the kernel's
    layout (``planar_kernel.CONTROL``).
    """

    def __init__(self, params: Sequence[PlanarLanderParams], sim_dt: float = DEFAULT_PLANAR_SIM_DT):
        self.sim_dt = _check_sim_dt(sim_dt)
        if len(params) == 0:
            raise ValueError("params must hold at least one PlanarLanderParams")
        n = len(params)
        self.tables = TableSet()
        self.params: list[PlanarLanderParams] = list(params)
        self.param_rows = np.zeros((n, PK.N_PARAMS))
        self.state = np.zeros((n, PK.N_STATE))
        self.state0 = np.zeros((n, PK.N_STATE))  # exact touchdown states
        self.acc = np.zeros((n, PK.N_ACC))
        self.controls = np.zeros((n, PK.N_CONTROLS))
        self.energy0 = np.zeros(n)
        self.constants = np.zeros((n, N_CONST))
        self.touchdowns: list[Touchdown] = [None] * n  # type: ignore[list-item]  # set below
        self._cache: dict[int, tuple] = {}
        for i, p in enumerate(params):
            self.reset_one(i, p)

    @property
    def n(self) -> int:
        return self.state.shape[0]

    def reset_one(self, i: int, params: PlanarLanderParams) -> None:
        """Put lander ``i`` at its first foot contact with new parameters (passive controls)."""
        hit = self._cache.get(id(params))
        if hit is None or hit[0] is not params:
            if len(self._cache) >= 64:
                self._cache.clear()
            hit = self._cache[id(params)] = (params, *self._touchdown(params))
        _, row, td, state, acc, energy0, controls, constants = hit
        self.params[i] = params
        self.param_rows[i] = row
        self.touchdowns[i] = td
        self.state0[i] = td.state
        self.state[i] = state
        self.acc[i] = acc
        self.energy0[i] = energy0
        self.controls[i] = controls
        self.constants[i] = constants

    def _touchdown(self, params: PlanarLanderParams) -> tuple:
        row = pack_planar(params, self.tables)
        td = touchdown(params)
        c = params.leg.effective_hinge_damping
        controls = controls_row(c, c, False, False)
        state = td.state[None, :].copy()
        energy = np.zeros((1, 4))
        PK.energy_batch(state, row[None, :], self.tables.array, controls[None, :], 0.0, energy)
        PK.start_leapfrog(state, row[None, :], self.tables.array, controls[None, :], self.sim_dt)
        acc = initial_acc(params, td.state, self.tables.array, row)
        constants = landing_constants(params, td.state, row, td.time_from_release_s)
        return row, td, state[0], acc, float(energy[0, :3].sum()), controls, constants

    def set_controls(self, damping: np.ndarray, ratchet: np.ndarray) -> None:
        """Store (N, 2) hinge damping [N m s/rad] and (N, 2) ratchet flags as the controls."""
        d = np.asarray(damping, dtype=float)
        r = np.asarray(ratchet)
        self.controls[:, PK.CONTROL.DAMPING1] = d[:, 0]
        self.controls[:, PK.CONTROL.DAMPING23] = d[:, 1]
        self.controls[:, PK.CONTROL.RATCHET1] = r[:, 0] != 0
        self.controls[:, PK.CONTROL.RATCHET23] = r[:, 1] != 0

    def step(self, damping: np.ndarray, ratchet: np.ndarray, n_substeps: int,
             active: np.ndarray | None = None) -> None:
        """Advance every (``active``) lander by ``n_substeps * sim_dt`` seconds with the given
        controls: ``damping`` (N, 2) [N m s/rad], ``ratchet`` (N, 2) (leg 1, legs 2-3)."""
        self.set_controls(damping, ratchet)
        mask = PK.EVERY if active is None else np.ascontiguousarray(active, dtype=np.bool_)
        PK.step_batch(self.state, self.acc, self.param_rows, self.tables.array, self.controls,
                      int(n_substeps), self.sim_dt, mask)

    def check_finite(self) -> None:
        bad = np.flatnonzero(self.acc[:, PK.ACC.NONFINITE])
        if bad.size:
            i = int(bad[0])
            raise SimulationError(
                f"planar lander {i} became non-finite at t = {self.acc[i, PK.ACC.T]:.6g} s after "
                f"touchdown (sim_dt = {self.sim_dt:g} s); its parameters: "
                f"{self.params[i].to_dict()}. A smaller sim_dt or less extreme parameters keep it "
                "finite.")

    def energies(self) -> np.ndarray:
        """(N, 4): kinetic, gravitational, elastic energy now, and the soil's dissipation [J]."""
        out = np.zeros((self.n, 4))
        PK.energy_batch(self.state, self.param_rows, self.tables.array, self.controls,
                        self.sim_dt, out)
        return out

    def observables(self) -> np.ndarray:
        """(N, N_OBS): the observables of ``planar_kernel.geometry_batch`` for the current
        states, columns ``planar_kernel.OBS`` (the payload's height and normal velocity, its
        speed, the feet's distances from the ground, the stability margin, the corners' lowest
        distance, the CoM along the slope)."""
        out = np.zeros((self.n, PK.N_OBS))
        PK.geometry_batch(self.state, self.param_rows, out)
        return out

    def metrics_array(self, indices: Sequence[int] | None = None) -> np.ndarray:
        """(k, N_METRICS) metrics of some landers (all by default), columns ``METRIC``."""
        idx = np.arange(self.n) if indices is None else np.asarray(indices, dtype=int)
        e = self.energies()[idx]
        obs = self.observables()[idx]
        return metrics_array(self.acc[idx], self.constants[idx], self.energy0[idx],
                             e[:, :3].sum(1), e[:, 3], obs, self.state[idx])

    def metrics(self, i: int) -> PlanarMetrics:
        return metrics_from_row(self.metrics_array([i])[0])

    def all_metrics(self) -> list[PlanarMetrics]:
        return [metrics_from_row(r) for r in self.metrics_array()]


@dataclass(frozen=True)
class PlanarLandingResult:
    """One planar landing: its metrics, touchdown and, when recorded, its time history."""

    params: PlanarLanderParams
    metrics: PlanarMetrics
    touchdown: Touchdown
    time: np.ndarray | None = None  # since touchdown [s]
    states: np.ndarray | None = None  # (T, N_STATE), columns planar_kernel.STATE
    acceleration: np.ndarray | None = None  # the payload's n . C'' over each interval [m/s^2]
    ground_force: np.ndarray | None = None  # total normal ground force [N]
    margin: np.ndarray | None = None  # stability margin [m]
    energy_error: np.ndarray | None = None  # energy + dissipated - initial [J]


def _steps(duration_s: float, sim_dt: float) -> int:
    if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r} is outside its valid range (0, inf) s")
    return max(1, int(round(duration_s / sim_dt)))


def _controls(params: PlanarLanderParams, damping, ratchet) -> tuple[np.ndarray, np.ndarray]:
    c = params.leg.effective_hinge_damping
    d = np.array([[c, c]]) if damping is None else np.broadcast_to(
        np.asarray(damping, dtype=float), (2,))[None, :].copy()
    if not np.all(np.isfinite(d)) or np.any(d < 0.0):
        raise ValueError(f"damping = {damping!r} is outside its valid range [0, inf) N m s/rad")
    r = np.broadcast_to(np.asarray(ratchet, dtype=bool), (2,))[None, :].copy()
    return d, r


def simulate_planar_landing(
    params: PlanarLanderParams | None = None,
    *,
    sim_dt: float = DEFAULT_PLANAR_SIM_DT,
    duration_s: float = DEFAULT_DURATION_S,
    damping: float | Sequence[float] | None = None,
    ratchet: bool | Sequence[bool] = False,
    record_every: int | None = 10,
) -> PlanarLandingResult:
    """Simulate one planar landing for ``duration_s`` after the first foot contact.

    ``damping``: hinge damping of leg 1 and legs 2-3 [N m s/rad] (one value for all, or two;
    default the leg's ``effective_hinge_damping``); ``ratchet``: engaged from touchdown on
    (one flag or two). ``record_every`` substeps a sample of the time history is kept
    (``None``: metrics only). Raises :class:`SimulationError` if the state goes non-finite.
    """
    params = PlanarLanderParams() if params is None else params
    d, r = _controls(params, damping, ratchet)
    n_total = _steps(duration_s, _check_sim_dt(sim_dt))
    batch = PlanarLanderBatch([params], sim_dt)
    if record_every is None:
        batch.step(d, r, n_total)
        batch.check_finite()
        return PlanarLandingResult(params, batch.metrics(0), batch.touchdowns[0])
    if int(record_every) < 1:
        raise ValueError(f"record_every = {record_every!r} is outside its valid range [1, inf)")
    every = int(record_every)
    n_rec = n_total // every
    time = np.empty(n_rec + 1)
    states = np.empty((n_rec + 1, PK.N_STATE))
    hist = np.empty((n_rec + 1, 4))
    A = PK.ACC
    dissipated = (A.W_HINGE, A.W_GROUND, A.W_FRICTION, A.W_STOP, A.W_RATCHET, A.W_BODY)

    def sample(k: int) -> None:
        a = batch.acc[0]
        e = batch.energies()[0]
        time[k] = a[A.T]
        states[k] = batch.state[0]
        hist[k] = (a[A.ACC], a[A.FN], batch.observables()[0, PK.OBS.MARGIN],
                   e.sum() + sum(a[w] for w in dissipated) - batch.energy0[0])

    batch.set_controls(d, r)
    sample(0)
    hist[0, 0] = 0.0
    for k in range(1, n_rec + 1):
        batch.step(d, r, every)
        sample(k)
    rest = n_total - n_rec * every
    if rest:
        batch.step(d, r, rest)
    batch.check_finite()
    return PlanarLandingResult(
        params, batch.metrics(0), batch.touchdowns[0], time=time, states=states,
        acceleration=hist[:, 0], ground_force=hist[:, 1], margin=hist[:, 2],
        energy_error=hist[:, 3])


def simulate_planar_batch(
    params: Sequence[PlanarLanderParams],
    *,
    sim_dt: float = DEFAULT_PLANAR_SIM_DT,
    duration_s: float = DEFAULT_DURATION_S,
    ratchet: bool | Sequence[bool] = False,
) -> list[PlanarMetrics]:
    """Simulate many passive landings in one batched kernel call; returns their metrics."""
    batch = PlanarLanderBatch(params, sim_dt)
    n = len(params)
    n_total = _steps(duration_s, batch.sim_dt)
    damping = np.array([[p.leg.effective_hinge_damping] * 2 for p in params])
    engaged = np.broadcast_to(np.asarray(ratchet, dtype=bool), (2,))
    batch.step(damping, np.broadcast_to(engaged, (n, 2)), n_total)
    batch.check_finite()
    return batch.all_metrics()

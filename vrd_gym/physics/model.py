"""From :class:`~vrd_gym.params.LanderParams` to the kernel's arrays (parameter rows, drum tables).

This is the only place that knows both the parameter object and the kernel's row layout.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import LanderParams
from . import kernel as K
from .kernel import Acc, Par, State
from .synthesis import TABLE_POINTS, VRDDesign, synthesize

__all__ = [
    "TableSet",
    "drum_table",
    "initial_acc",
    "initial_state",
    "pack",
    "pack_params",
    "spring_torque_parameters",
]


def spring_torque_parameters(params: LanderParams) -> tuple[float, float, VRDDesign | None]:
    """(M_0, k, design) of the spring model: Table 4 defaults, or from the synthesised drum.

    ``vrd``: M_0 is the drum torque at touchdown, k unused. ``vrd-eq27``: unless given, M_0 and
    k are the least-squares fit of Eq 27 to the synthesised drum torque over the stroke.
    """
    m0, k = params.spring_torque_parameters()
    design = None
    if params.spring_model in ("vrd", "vrd-eq27"):
        design = synthesize(params)
        if params.spring_model == "vrd":
            return design.preload_torque_Nm, 0.0, design
        if math.isnan(m0):
            m0 = design.eq27_preload_Nm
        if math.isnan(k):
            k = design.eq27_rate_Nm_per_rad
    return m0, k, design


def drum_table(design: VRDDesign) -> np.ndarray:
    """(2, G): the drum torque on the uniform deflection grid and the running integral of
    (torque - M_0), exact for the linear interpolation the kernel uses."""
    torque = design.torque_Nm
    excess = torque - torque[0]
    h = design.phi_grid[1] - design.phi_grid[0]
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (excess[1:] + excess[:-1]) * h)])
    return np.stack([torque, cumulative])


class TableSet:
    """The drum tables of a batch, one row per distinct design (most batches need one)."""

    def __init__(self) -> None:
        self._rows: list[np.ndarray] = [np.zeros((2, TABLE_POINTS))]
        self._index: dict[int, int] = {}
        self._designs: list[VRDDesign] = []  # keeps ids alive
        self.array = np.stack(self._rows)

    def row_for(self, design: VRDDesign | None) -> int:
        if design is None:
            return 0
        key = id(design)
        if key not in self._index:
            self._designs.append(design)
            self._rows.append(drum_table(design))
            self._index[key] = len(self._rows) - 1
            self.array = np.stack(self._rows)
        return self._index[key]


def pack_params(params: LanderParams, table_row: int = 0) -> np.ndarray:
    """The kernel's parameter row for ``params`` (the drum table must sit at ``table_row``)."""
    m0, k, design = spring_torque_parameters(params)
    row = np.zeros(K.N_PARAMS)
    row[Par.MC] = params.chassis_mass_per_leg_kg
    row[Par.ML] = params.leg_mass_kg
    row[Par.A] = params.leg_com_distance_m
    row[Par.JQ] = params.leg_inertia_about_com_kgm2
    row[Par.S] = params.leg_length_m
    row[Par.TH0] = params.rest_angle_rad
    row[Par.PHI_END] = params.stroke_angle_rad
    row[Par.KGD] = params.ground_stiffness_N_per_m
    row[Par.CGD] = params.ground_damping_Ns_per_m
    row[Par.MU] = params.ground_friction
    row[Par.VTOL] = params.friction_velocity_tolerance_m_s
    row[Par.G] = params.gravity_m_s2
    row[Par.SPRING] = K.SPRING_CODES[params.spring_model]
    row[Par.M0] = m0
    row[Par.K] = k
    row[Par.F] = params.preload_sharpness_per_rad
    row[Par.KEND] = params.end_stop_stiffness_Nm_per_rad
    row[Par.CEND] = params.end_stop_damping_Nms_per_rad
    row[Par.TABLE] = table_row
    row[Par.TABLE_DPHI] = params.stroke_angle_rad / (TABLE_POINTS - 1)
    if design is not None and params.spring_model == "vrd":
        row[Par.TABLE_DPHI] = design.phi_grid[1] - design.phi_grid[0]
    return row


def initial_state(params: LanderParams) -> np.ndarray:
    """The state at the touchdown instant, from the analytic free fall.

    During free fall nothing inside the lander moves (every body falls at g and the spring sits
    at zero torque), so the leg is at rest at varphi = 0 and the foot touches the ground when
    the hinge is at s sin(-theta_0).
    """
    state = np.zeros(len(State))
    state[State.Y] = -params.leg_length_m * math.sin(params.rest_angle_rad)
    state[State.VY] = -params.touchdown_speed_m_s
    return state


def initial_acc(state: np.ndarray | None = None) -> np.ndarray:
    """A fresh accumulator row (metrics running maxima start at -inf where that matters)."""
    acc = np.zeros(K.N_ACC)
    acc[Acc.PEAK_DEC] = -np.inf
    acc[Acc.PEAK_DEC_STROKE] = -np.inf
    acc[Acc.PEAK_SF] = -np.inf
    acc[Acc.T_BOTTOM] = -1.0
    acc[Acc.Y_MIN] = np.inf if state is None else state[State.Y]
    acc[Acc.Y_INV] = np.nan
    acc[Acc.T_INV] = np.nan
    acc[Acc.Y_MAX_POST] = -np.inf
    return acc


def pack(params: LanderParams, tables: TableSet) -> np.ndarray:
    """The parameter row for ``params``, registering its drum in ``tables`` when it has one."""
    design = synthesize(params) if params.spring_model == "vrd" else None
    return pack_params(params, tables.row_for(design))

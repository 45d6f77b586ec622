"""From :class:`~vrd_gym.params.LanderParams` to the kernel's arrays (parameter rows, drum tables).

This is the only place that knows both the parameter object and the kernel's row layout.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from ..params import LanderParams
from . import kernel as K
from .kernel import Acc, Par, State
from .synthesis import TABLE_POINTS, VRDDesign, synthesize

__all__ = [
    "SPARE_TABLES",
    "TableSet",
    "drum_design",
    "drum_table",
    "initial_acc",
    "initial_state",
    "pack",
    "pack_params",
    "spring_torque_parameters",
    "stiffest_vibration",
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


#: Drum tables a :class:`TableSet` keeps for designs no lander uses any more, so that a design
#: that comes back (a domain that draws from a few drums) finds its table; beyond this the least
#: recently released is dropped and its row reused.
SPARE_TABLES = 64


class TableSet:
    """The drum tables of a batch, one row of ``array`` per design in use (most batches need one).

    Row 0 is the no-drum row of the other spring models. A batch whose landers change designs
    (a domain that draws a drum parameter) *acquires* the row of a lander's new design and
    *releases* the old one: a row no lander uses stays cached for :data:`SPARE_TABLES` releases
    and is then reused, so the set holds at most (landers + SPARE_TABLES + 1) rows however many
    designs pass through it. ``array`` grows in place by doubling (read it at each kernel call).
    Rows registered with :meth:`row_for` alone, without :meth:`acquire`, count as released.
    """

    def __init__(self, spare: int = SPARE_TABLES) -> None:
        if int(spare) < 1:
            raise ValueError(f"spare = {spare!r} is outside its valid range [1, inf)")
        self.spare = int(spare)
        self.array = np.zeros((2, 2, TABLE_POINTS))  # rows 0 (no drum) and one free
        self._n_rows = 1
        self._row_of: dict[int, int] = {}  # id(design) -> row
        self._design: list[VRDDesign | None] = [None, None]  # keeps ids alive while they have rows
        self._users = [1, 0]  # landers holding each row (row 0 is never released)
        self._released: OrderedDict[int, None] = OrderedDict()  # unused rows, oldest first
        self._free: list[int] = []  # rows to reuse

    @property
    def n_designs(self) -> int:
        """Drum tables held (those in use and the spare ones)."""
        return len(self._row_of)

    def row_for(self, design: VRDDesign | None) -> int:
        """The row of ``design``'s table (registered if new); 0 for no drum. A row no lander
        has acquired stays valid for at least the next ``spare`` registrations."""
        if design is None:
            return 0
        row = self._register(design)
        if self._users[row] == 0:
            self._released[row] = None
            self._released.move_to_end(row)  # the most recently used
            self._drop_spare()
        return row

    def acquire(self, design: VRDDesign | None) -> int:
        """The row of ``design``'s table, held for one more user until :meth:`release`."""
        if design is None:
            return 0
        row = self._register(design)
        self._users[row] += 1
        self._released.pop(row, None)
        return row

    def release(self, row: int) -> None:
        """One user fewer of ``row`` (one that :meth:`acquire` gave)."""
        if row == 0:
            return
        self._users[row] -= 1
        if self._users[row] == 0:
            self._released[row] = None
            self._drop_spare()

    def _register(self, design: VRDDesign) -> int:
        row = self._row_of.get(id(design))
        if row is None:
            row = self._new_row()
            self.array[row] = drum_table(design)
            self._design[row] = design
            self._row_of[id(design)] = row
        return row

    def _new_row(self) -> int:
        if self._free:
            return self._free.pop()
        if self._n_rows == self.array.shape[0]:
            grown = np.zeros((2 * self._n_rows, *self.array.shape[1:]))
            grown[: self._n_rows] = self.array
            self.array = grown
            self._design.extend([None] * self._n_rows)
            self._users.extend([0] * self._n_rows)
        self._n_rows += 1
        return self._n_rows - 1

    def _drop_spare(self) -> None:
        while len(self._released) > self.spare:
            row, _ = self._released.popitem(last=False)
            del self._row_of[id(self._design[row])]
            self._design[row] = None
            self._free.append(row)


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


def drum_design(params: LanderParams) -> VRDDesign | None:
    """The synthesised drum whose table the kernel reads for ``params`` (None: no table)."""
    return synthesize(params) if params.spring_model == "vrd" else None


def pack(params: LanderParams, tables: TableSet) -> np.ndarray:
    """The parameter row for ``params``, registering its drum in ``tables`` when it has one."""
    return pack_params(params, tables.row_for(drum_design(params)))


# the leg angles at which the stiffest vibration is sought: |cos theta| from 0 to 1 (every angle
# the leg can take; the largest frequency is near the horizontal leg, cos theta = 1)
_COS_GRID = np.linspace(0.0, 1.0, 17)


def stiffest_vibration(params: LanderParams, design: VRDDesign | None = None
                       ) -> tuple[float, dict[str, float]]:
    """The angular frequency of the lander's stiffest vibration [rad/s], and the stiffnesses
    that set it by name (the ``LanderParams`` field, or ``"spring"`` for the torque law's
    steepest rate), what an explicit integrator step must resolve.

    The largest eigenvalue of ``M(theta)^-1 K(theta)`` over every leg angle: ``M`` the mass
    matrix of the equations of motion (docs/model.md §5), ``K`` the Hessian of the contacts'
    and the spring's potentials, all acting at once: the ground spring on the foot's height
    (gradient ``(1, s cos theta)``), the end stop and the spring's steepest rate on varphi
    (``k`` plus ``(2/pi) M_0 f`` of the preload's arctan at 0, and the drum's steepest slope).
    The damping is integrated implicitly and the friction in closed form, so neither limits the
    step. ``design``: the synthesised drum of a ``vrd`` leg (synthesised here when None).
    """
    m0, k, drum = spring_torque_parameters(params)
    if params.spring_model == "vrd" and design is not None:
        drum = design
    spring_rate = abs(k) + (2.0 / math.pi) * abs(m0) * params.preload_sharpness_per_rad
    if params.spring_model == "vrd" and drum is not None:
        spring_rate = (2.0 / math.pi) * abs(m0) * params.preload_sharpness_per_rad \
            + drum.max_torque_rate_Nm_per_rad
    stiffness = {
        "ground_stiffness_N_per_m": params.ground_stiffness_N_per_m,
        "end_stop_stiffness_Nm_per_rad": params.end_stop_stiffness_Nm_per_rad,
        "spring": spring_rate,
    }
    ml, a, s = params.leg_mass_kg, params.leg_com_distance_m, params.leg_length_m
    j = ml * a * a + params.leg_inertia_about_com_kgm2
    mt = params.total_mass_per_leg_kg
    c = _COS_GRID
    kg = stiffness["ground_stiffness_N_per_m"]
    with np.errstate(over="ignore", invalid="ignore"):  # (absurd stiffnesses: inf, refused)
        k12 = kg * s * c
        k22 = kg * s * s * c * c + stiffness["end_stop_stiffness_Nm_per_rad"] + spring_rate
        m12 = ml * a * c
        det_m = mt * j - m12 * m12
        trace = kg * j + k22 * mt - 2.0 * k12 * m12
        det_k = kg * k22 - k12 * k12
        lam = (trace + np.sqrt(np.maximum(trace * trace - 4.0 * det_m * det_k, 0.0))) \
            / (2.0 * det_m)
    return float(math.sqrt(np.max(lam))) if np.all(lam >= 0.0) else math.inf, stiffness

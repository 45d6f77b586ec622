"""The named row layouts: every metric lands under its own name, every accumulator is carried."""

import dataclasses
import inspect
import math

import numpy as np

from vrd_gym.envs import _step as S
from vrd_gym.params import LanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics import metrics as M
from vrd_gym.physics.kernel import Acc
from vrd_gym.physics.metrics import DropConst, DropMetrics, Metric


def test_the_metric_layout_is_the_dropmetrics_fields_in_order():
    names = [f.name for f in dataclasses.fields(DropMetrics)]
    assert [m.name for m in Metric] == names
    assert [int(m) for m in Metric] == list(range(len(names)))
    assert M.METRIC_NAMES == tuple(names) and M.N_METRICS == len(names)


class _Recorder:
    """An output row that records which columns are written, in order."""

    def __init__(self):
        self.writes: list[int] = []
        self.values: dict[int, float] = {}

    def __setitem__(self, key, value):
        self.writes.append(key)
        self.values[key] = value


def test_metrics_row_writes_every_metric_once_and_by_name():
    o = _Recorder()
    a = np.arange(1.0, K.N_ACC + 1.0)
    M.metrics_row.py_func(a, 0.1, np.arange(1.0, M.N_DROP_CONSTANTS + 1.0), 10.0, 9.0, o)
    assert all(isinstance(k, Metric) for k in o.writes)  # every write names its column
    assert sorted(o.writes) == list(Metric)  # each metric exactly once


def test_each_metric_carries_its_own_accumulator():
    """Distinct values in every accumulator: each one must come back under its own name (a
    reordered DropMetrics or metrics layout would put them under another)."""
    p = LanderParams()
    a = np.zeros(K.N_ACC)
    for k, col in enumerate(Acc):
        a[col] = 0.001 * (k + 1) + 1.0
    a[Acc.INVERTED] = a[Acc.BOTTOMED] = a[Acc.LIFTOFF] = 1.0
    a[Acc.CRASHED] = 0.0
    state0 = np.zeros(len(K.State))
    state0[K.State.Y] = 5.0
    m = M.metrics_from_acc(p, a, state0, 3.0, 2.5)
    direct = {
        "E_d": Acc.ED, "peak_deceleration": Acc.PEAK_DEC,
        "peak_deceleration_stroke": Acc.PEAK_DEC_STROKE, "peak_specific_force": Acc.PEAK_SF,
        "bottom_out_time": Acc.T_BOTTOM, "max_deflection": Acc.PHI_MAX,
        "peak_ground_force": Acc.PEAK_FN, "dissipated_hinge": Acc.W_HINGE,
        "dissipated_ground": Acc.W_GROUND, "dissipated_friction": Acc.W_FRICTION,
        "dissipated_end_stop": Acc.W_STOP, "dissipated_ratchet": Acc.W_RATCHET,
        "duration": Acc.T, "deceleration_time": Acc.T_INV,
    }
    for name, col in direct.items():
        assert getattr(m, name) == a[col], name
    constants = M.drop_constants(p)
    assert m.touchdown_time == constants[DropConst.TOUCHDOWN_TIME] == p.touchdown_time_s
    assert m.touchdown_velocity == p.touchdown_speed_m_s
    assert m.best_possible_deceleration == p.best_possible_deceleration_m_s2
    assert m.Y_d == 5.0 - a[Acc.Y_INV]
    assert m.D == p.effective_drop_height_m + m.Y_d
    assert m.rebound_height == a[Acc.Y_MAX_POST] - a[Acc.Y_INV]
    assert m.peak_over_best == a[Acc.PEAK_DEC] / p.best_possible_deceleration_m_s2
    assert (m.inverted, m.bottomed_out, m.lifted_off, m.crashed) == (True, True, True, False)
    assert (m.energy_initial, m.energy_final) == (3.0, 2.5)
    dissipated = sum(a[c] for c in (Acc.W_HINGE, Acc.W_GROUND, Acc.W_FRICTION, Acc.W_STOP,
                                    Acc.W_RATCHET))
    assert math.isclose(m.energy_balance_error, abs(2.5 + dissipated - 3.0))


def test_the_block_carries_every_accumulator():
    """Each accumulator column is read into the SIMD block and written back by name, or is one
    the call computes itself; a new column left out would otherwise be silently dropped."""
    load = inspect.getsource(K._load_accumulators.py_func)
    store = inspect.getsource(K._store_accumulators.py_func)
    computed = {Acc.PEAK_SF, Acc.NONFINITE}  # from the peak and g; from the state
    for col in set(Acc) - computed:
        if col not in (Acc.COS_TH, Acc.SIN_TH):  # (computed from the state at the start)
            assert f"sc[_Row.{col.name}, j] = acc[i, Acc.{col.name}]" in load, col
        assert f"acc[i, Acc.{col.name}] = sc[_Row.{col.name}, j]" in store, col
    assert len(load.splitlines()) - 2 == len(Acc) - len(computed) - 2
    assert len(store.splitlines()) - 2 == len(Acc) - len(computed)


def test_the_former_flat_names_still_resolve():
    assert K.A_T is Acc.T and K.P_MC is K.Par.MC and K.N_ACC == len(Acc)
    assert S.F_STATUS is S.EnvRow.STATUS and S.N_F == len(S.EnvRow) + S.N_PARAM_OBS - 1

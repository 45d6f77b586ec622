"""The constitutive laws (physics/laws.py) against their definitions, and the compile cache."""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vrd_gym
from vrd_gym.params import SPRING_MODELS, LanderParams
from vrd_gym.physics import kernel as K
from vrd_gym.physics import laws, layout
from vrd_gym.physics.jit import source_fingerprint
from vrd_gym.physics.model import TableSet, pack

# the laws' Python forms: the same arithmetic as compiled
coulomb = laws.coulomb_friction.py_func
contact = laws.ground_contact.py_func
stop = laws.end_stop.py_func


@pytest.mark.parametrize("spring", SPRING_MODELS)
def test_spring_potential_is_the_integral_of_its_torque(spring):
    """V_k' = M_k for every spring model (the energy balance relies on it), drum included."""
    p = LanderParams(spring_model=spring)
    tables = TableSet()
    row = pack(p, tables)
    phi = np.linspace(-0.05, 1.2 * p.stroke_angle_rad, 40_001)  # (beyond the stroke too)
    torque, potential = np.array([K.spring_torque(x, row, tables.array) for x in phi]).T
    assert K.spring_torque(0.0, row, tables.array)[1] == 0.0
    # the torque's running trapezoid integral against the potential (the grid resolves the
    # preload's engagement, 1/f = 2 mrad, to about 1e-8 of the potential)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (torque[1:] + torque[:-1]) * np.diff(phi))])
    assert np.abs(potential - potential[0] - integral).max() < 1e-7 * np.abs(potential).max()


def test_drum_lookup_interpolates_its_table_and_holds_its_end():
    p = LanderParams()
    tables = TableSet()
    row = pack(p, tables)
    table = tables.array[int(row[K.Par.TABLE])]
    n = table.shape[1]
    h = row[K.Par.TABLE_DPHI]
    m0 = row[K.Par.M0]
    flat = tables.array.ravel()
    base = int(row[K.Par.TABLE]) * 2 * n
    nodes = np.arange(n) * h
    end = table[0, -1] - m0
    for phi in np.linspace(1e-6, 1.3 * nodes[-1], 997):
        x = phi / h
        got = laws.drum_excess.py_func(x, flat, base, n, m0, end)
        want = np.interp(phi, nodes, table[0]) - m0  # constant beyond the last node
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)
    # any deflection gives a valid index (NaN, negative, huge)
    for x in (math.nan, -5.0, 1e300):
        laws.drum_excess.py_func(x, flat, base, n, m0, end)


@pytest.mark.parametrize("v", [-0.5, -0.02, -0.004, 0.0, 0.003, 0.01, 0.3])
@pytest.mark.parametrize("dtw", [0.0, 1e-4, 1e-2])
def test_friction_is_the_band_law_at_the_velocity_after_the_step(v, dtw):
    """Implicit Coulomb: the force is -mu F_n sat(v1 / vtol) at the velocity v1 = v + dtw F_t
    it leaves, so a foot in the band stops without chattering; dtw = 0 is the continuous law."""
    mu_n, vtol = 3.0, 0.01
    ft = coulomb(mu_n, v, vtol, dtw)
    v1 = v + dtw * ft
    assert ft == pytest.approx(-mu_n * max(-1.0, min(1.0, v1 / vtol)), rel=1e-12, abs=1e-15)
    assert abs(ft) <= mu_n and ft * v <= 0.0  # bounded by mu F_n, opposes the motion
    assert coulomb(0.0, v, vtol, dtw) == 0.0 and coulomb(-1.0, v, vtol, dtw) == 0.0


def test_ground_and_end_stop_push_but_never_pull():
    rng = np.random.default_rng(1)
    for yp, vyp, over, vphi in rng.normal(0.0, [0.01, 1.0, 0.05, 20.0], (2000, 4)):
        fk, cg = contact(yp, vyp, 4000.0, 0.4)
        assert laws.ground_normal_force.py_func(fk, cg, vyp) >= 0.0
        assert (fk, cg) == (0.0, 0.0) if yp >= 0.0 else fk >= 0.0
        ks, cs = stop(over, vphi, 300.0, 0.1)
        assert ks + cs * vphi >= 0.0
        assert (ks, cs) == (0.0, 0.0) if over <= 0.0 else ks >= 0.0
    assert laws.ground_potential.py_func(0.01, 4000.0) == 0.0
    assert laws.ground_potential.py_func(-0.01, 4000.0) == pytest.approx(0.2)
    assert laws.end_stop_potential.py_func(-0.1, 300.0) == 0.0


def test_kinetic_energy_is_the_mass_matrix_form():
    rng = np.random.default_rng(2)
    for mt, mla, j, th, vy, vphi in rng.uniform(-1.0, 1.0, (200, 6)) * [1, 0.01, 1e-4, 3, 5, 50]:
        mt, j = abs(mt) + 0.1, abs(j) + 1e-5
        cth = math.cos(th)
        mass = np.array([[mt, mla * cth], [mla * cth, j]])
        v = np.array([vy, vphi])
        assert laws.kinetic_energy.py_func(mt, mla, j, cth, vy, vphi) == pytest.approx(
            0.5 * v @ mass @ v, rel=1e-12, abs=1e-15)


def test_compiled_entry_points_are_keyed_on_the_laws_they_inline():
    key = source_fingerprint((laws, layout))
    for fn in (K.run_block, K.energy_batch, K.spring_torque):
        assert fn._cache._extra_key == key


def test_a_changed_dependency_recompiles_a_cached_function(tmp_path):
    """numba's own cache would keep the first version of an inlined helper from another file;
    ``cached_njit`` keys the entry on that file's source, so the edit takes effect."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "main.py").write_text(textwrap.dedent("""
        from vrd_gym.physics.jit import cached_njit
        from . import dep

        @cached_njit(dep)
        def value():
            return dep.law()
    """))
    law = "import numba\n\n@numba.njit(inline='always')\ndef law():\n    return {}\n"
    run = [sys.executable, "-c", "from pkg.main import value; print(value())"]
    root = os.path.dirname(os.path.dirname(vrd_gym.__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), root]),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    for answer in (1, 2):
        (pkg / "dep.py").write_text(law.format(answer))
        out = subprocess.run(run, env=env, capture_output=True, text=True, check=True)
        assert out.stdout.strip() == str(answer)

"""The vrd-gym command line."""

import json
import subprocess
import sys

import pytest

from vrd_gym.cli import main

KEYS = {
    "peak_specific_force", "peak_deceleration", "theoretical_best", "eta_E_eff", "E_d", "Y_d",
    "D", "best_possible_deceleration", "touchdown_velocity", "rebound_height", "bottomed_out",
    "energy_balance_error",
}


def test_simulate_json_has_every_key(capsys):
    assert main(["simulate", "--json", "--duration", "0.4"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out)
    assert out["touchdown_velocity"] == pytest.approx(3.1321, abs=1e-4)
    assert out["params"]["spring_model"] == "vrd"


def test_simulate_options(capsys, tmp_path):
    png = tmp_path / "drop.png"
    argv = ["simulate", "--spring", "linear", "--undamped", "--gravity", "mars",
            "--drop-height", "0.3", "--mass", "1.2", "--leg-mass", "0.01",
            "--leg-mass-position", "0.6", "--hinge-damping", "0.02", "--ground-stiffness", "5000",
            "--ground-damping", "1", "--ground-friction", "0.2", "--ratchet", "--sim-dt", "1e-4",
            "--duration", "0.5", "--plot", str(png)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "peak deceleration" in text and "linear (undamped)" in text
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    "argv, option",
    [
        (["--mass", "-1"], "--mass"),
        (["--leg-mass-position", "2"], "--leg-mass-position"),
        (["--gravity", "pluto"], "--gravity"),
        (["--sim-dt", "0"], "--sim-dt"),
        (["--duration", "-2"], "--duration"),
        (["--spring", "coil"], "--spring"),
        (["--drop-height", "abc"], "--drop-height"),
    ],
)
def test_bad_values_exit_nonzero_with_one_line(argv, option):
    proc = subprocess.run(
        [sys.executable, "-m", "vrd_gym.cli", "simulate", *argv],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr

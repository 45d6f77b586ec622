"""`vrd-gym simulate --planar`: summary, JSON under the metrics' names, the plot, bad options."""

import json

import pytest

from vrd_gym.cli import main
from vrd_gym.physics.planar_metrics import METRIC_NAMES


def test_planar_summary(capsys):
    assert main(["simulate", "--planar", "--slope", "4", "--horizontal-velocity", "0.2",
                 "--pitch", "2", "--pitch-rate", "10", "--ground-friction", "0.3",
                 "--drop-height", "0.2", "--duration", "0.3"]) == 0
    out = capsys.readouterr().out
    for label in ("slope", "touchdown", "smallest stability margin", "outcome",
                  "energy balance error"):
        assert label in out


def test_planar_json_carries_every_metric(capsys):
    assert main(["simulate", "--planar", "--json", "--soil", "plastic", "--soil-restitution",
                 "0.4", "--spring", "linear", "--undamped", "--ratchet", "--duration", "0.2"]) == 0
    payload = json.loads(capsys.readouterr().out)
    for name in METRIC_NAMES:
        assert name in payload
    assert payload["params"]["soil_model"] == "plastic"
    assert payload["params"]["soil_restitution"] == 0.4
    assert payload["params"]["leg"]["spring_model"] == "linear"
    assert payload["dissipated_soil"] > 0.0
    assert payload["first_contact"] == "all"


def test_planar_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    path = tmp_path / "landing.png"
    assert main(["simulate", "--planar", "--slope", "-6", "--duration", "0.2",
                 "--plot", str(path)]) == 0
    assert path.stat().st_size > 10_000
    assert "plot written" in capsys.readouterr().out


@pytest.mark.parametrize("argv, option", [
    (["--planar", "--slope", "75"], "--slope"),
    (["--planar", "--pitch-rate", "1000"], "--pitch-rate"),
    (["--planar", "--soil-restitution", "0.5"], "--soil-restitution"),  # the paper's soil has none
    (["--planar", "--horizontal-velocity", "nan"], "--horizontal-velocity"),
    (["--planar", "--sim-dt", "0"], "--sim-dt"),
    (["--slope", "5"], "--slope"),  # the one-third model has no slope
])
def test_bad_planar_options_are_one_line_errors(argv, option, capsys):
    with pytest.raises(SystemExit) if "nan" in argv else _no_exit():
        rc = main(["simulate", *argv])
        assert rc == 2
    err = capsys.readouterr().err
    assert option in err and err.count("\n") == 1


class _no_exit:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

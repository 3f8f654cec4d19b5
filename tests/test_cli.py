import json

import pytest

from uprightnet.cli.main import main


def horizon_json(capsys, pitch: str, roll: str) -> dict:
    argv = ["horizon", "--pitch", pitch, "--roll", roll, "--focal", "500", "--size", "640x480", "--json"]
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_horizon_verb_worked_example(capsys):
    out = horizon_json(capsys, "10", "0")
    assert out["horizon_left_y"] == pytest.approx(327.663, abs=1e-3)
    assert out["horizon_right_y"] == pytest.approx(327.663, abs=1e-3)
    assert out["up"] == pytest.approx([0.0, -0.984808, 0.173648], abs=1e-6)


def test_horizon_rolled_descends_right(capsys):
    out = horizon_json(capsys, "0", "5")
    assert out["horizon_right_y"] > out["horizon_left_y"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--size", "640"], "WIDTHxHEIGHT"),
        (["--size", "0x480"], "positive"),
        (["--focal", "-1"], "focal"),
        (["--pitch", "120"], "pitch"),
    ],
)
def test_bad_input_is_one_line_and_nonzero(capsys, argv, message):
    base = {"--pitch": "10", "--roll": "0", "--focal": "500", "--size": "640x480"}
    base.update(dict(zip(argv[::2], argv[1::2], strict=True)))
    args = ["horizon"] + [x for kv in base.items() for x in kv]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_no_verb_prints_help(capsys):
    assert main([]) == 2
    assert "horizon" in capsys.readouterr().out

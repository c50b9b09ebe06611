"""``quadsitl fly`` with link impairments: the flags reach the plant, bad values exit 2.

The flags are the plant's own (``--sensor-delay-s`` ... ``--link-seed``) plus the ``--link
DELAY[,JITTER[,LOSS]]`` shorthand for both directions. Lockstep flights are deterministic, so
every number here is exact: the loop latency is the two delays (the sensor side quantized to
2 ms control ticks), a seed gives the same flight.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from link.config import ConfigError
from link.shaping import Impairment
from tuning.cli import main
from tuning.cli.fly import parse_link

ROOT = Path(__file__).resolve().parents[1]
QUADSITL = [sys.executable, "-m", "tuning.cli"]


def fly_json(capsys, *args: str) -> dict:
    """``quadsitl fly ... --json`` in this process; its one JSON object."""
    assert main(["fly", *args, "--json"]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    return json.loads(line)


@pytest.mark.parametrize("text, expected", [
    ("10ms,1ms,5%", Impairment(0.010, 0.001, 0.05)),
    ("20ms", Impairment(0.020, 0.0, 0.0)),
    ("10,1ms", Impairment(0.010, 0.001, 0.0)),  # a bare number takes the last item's unit
    ("0.01", Impairment(0.010, 0.0, 0.0)),        # seconds when no item has a unit
    ("0,0,0.1", Impairment(0.0, 0.0, 0.1)),
])
def test_link_shorthand_parses_delay_jitter_loss(text, expected):
    got = parse_link(text)
    assert got.delay_s == pytest.approx(expected.delay_s, abs=1e-15)
    assert got.jitter_s == pytest.approx(expected.jitter_s, abs=1e-15)
    assert got.loss == pytest.approx(expected.loss, abs=1e-15)


@pytest.mark.parametrize("text, fragment", [
    ("10ms,1ms,100%", "--link: loss must be in [0, 100) %, got '100%'"),
    ("10ms,1ms,5%,3", "--link: expected DELAY[,JITTER[,LOSS]], e.g. 10ms,1ms,5%"),
    ("-5ms", "--link: not a duration: '-5ms'"),
    ("10ms,,5%", "--link: expected DELAY[,JITTER[,LOSS]]"),
])
def test_bad_link_shorthand_names_the_flag(text, fragment):
    with pytest.raises(ConfigError) as err:
        parse_link(text)
    assert fragment in str(err.value)


def test_link_20ms_sets_the_loop_latency_and_says_so(capsys):
    data = fly_json(capsys, "step-roll", "--link", "20ms")
    link = data["link"]
    # 20 ms on the sensor side (ten 500 Hz ticks) plus 20 ms on the actuator side
    assert link["loop_latency_p50_s"] >= 0.020
    assert link["loop_latency_p50_s"] == pytest.approx(0.040, abs=1e-9)
    none = {"delay_s": 0.020, "jitter_s": 0.0, "loss": 0.0}
    assert data["link_conditions"] == {"sensor": none, "actuator": none, "seed": 0}


def test_one_direction_flag_overrides_the_shorthand(capsys):
    data = fly_json(capsys, "step-roll", "--link", "10ms", "--sensor-delay-s", "0")
    assert data["link_conditions"]["sensor"]["delay_s"] == 0.0
    assert data["link_conditions"]["actuator"]["delay_s"] == 0.010
    # the actuator side alone: 10 ms, ten 1 kHz physics steps
    assert data["link"]["loop_latency_p50_s"] == pytest.approx(0.010, abs=1e-9)


def test_sensor_loss_reaches_the_plant(capsys):
    data = fly_json(capsys, "step-roll", "--sensor-loss", "0.1", "--link-seed", "3")
    link = data["link"]
    assert link["sensor_lost"] > 0 and link["actuator_lost"] == 0
    assert 0.05 < link["sensor_lost"] / link["ticks"] < 0.15
    assert data["link_conditions"]["seed"] == 3


def test_the_same_link_seed_gives_the_same_flight(capsys, tmp_path):
    def flight(seed: str, name: str) -> tuple[dict, str]:
        csv = tmp_path / f"{name}.csv"
        data = fly_json(capsys, "step-roll", "--link", "2ms,1ms,10%", "--link-seed", seed,
                        "--csv", str(csv))
        return data, csv.read_text()
    a, a_rows = flight("7", "a")
    b, b_rows = flight("7", "b")
    _, c_rows = flight("8", "c")
    assert a_rows == b_rows and a["J"] == b["J"]
    assert a["link"]["sensor_lost"] == b["link"]["sensor_lost"] > 0
    assert c_rows != a_rows  # another seed, other losses and jitter


def test_no_link_flag_no_link_conditions(capsys):
    data = fly_json(capsys, "step-roll")
    assert "link_conditions" not in data
    assert data["link"]["loop_latency_p50_s"] == 0.0


def test_the_table_header_says_the_link_conditions(capsys):
    assert main(["fly", "step-roll", "--link", "4ms,0,5%", "--actuator-loss", "0"]) == 0
    header, *rest = capsys.readouterr().out.splitlines()
    assert ("lockstep over UDP, link sensor: delay 4 ms, jitter 0 ms, loss 5 %; actuator: "
            "delay 4 ms, jitter 0 ms, loss 0 % (seed 0)") in header
    (impaired,) = [line for line in rest if line.startswith("impaired: ")]
    assert " 0 actuator messages lost" in impaired


def test_an_inprocess_flight_under_link_flags_is_the_lockstep_flight(capsys):
    """The compiled loop flies the same seeded impairments and the float32 wire: the same J
    and step metrics as the plant and autopilot processes, to the last bit."""
    flags = ["step-roll", "--controller", "smc", "--link", "1ms,1ms,5%", "--link-seed", "4"]
    inprocess, lockstep = fly_json(capsys, *flags, "--inprocess"), fly_json(capsys, *flags)
    assert inprocess["link_conditions"] == lockstep["link_conditions"]
    assert inprocess["link_conditions"]["seed"] == 4 and lockstep["link"]["sensor_lost"] > 0
    assert inprocess["J"] == lockstep["J"] and inprocess["metrics"] == lockstep["metrics"]
    plain = fly_json(capsys, "step-roll", "--controller", "smc", "--inprocess")
    assert plain["J"] != inprocess["J"]


def test_json_over_a_real_process_is_one_object():
    run = subprocess.run(QUADSITL + ["fly", "step-roll", "--link", "2ms,0,5%", "--json"],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 0, run.stderr
    (line,) = run.stdout.splitlines()
    data = json.loads(line)
    assert data["link_conditions"]["sensor"] == {"delay_s": 0.002, "jitter_s": 0.0, "loss": 0.05}
    assert data["link"]["sensor_lost"] > 0


@pytest.mark.parametrize("args, message", [
    (["--link", "10ms,1ms,100%"], ("quadsitl: error: --link: loss must be in [0, 100) %, got "
                                   "'100%' (expected DELAY[,JITTER[,LOSS]], e.g. 10ms,1ms,5%)")),
    (["--sensor-loss", "1.5"], ("quadsitl: error: --sensor-*: key 'loss' must be >= 0 and < 1, "
                                "got 1.5")),
    (["--actuator-jitter-s", "-0.001"], ("quadsitl: error: --actuator-*: key 'jitter_s' must be "
                                         ">= 0, got -0.001")),
    (["--sensor-delay-s", "nan"], ("quadsitl: error: --sensor-*: key 'delay_s' must be finite, "
                                   "got nan")),
    (["--link-seed", "-1"], "quadsitl: error: --link-seed must be >= 0, got -1"),
])
def test_bad_link_values_exit_2_naming_the_flag_and_range(args, message):
    run = subprocess.run(QUADSITL + ["fly", "step-roll", *args], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == message + "\n"

"""A shortened soak: the driver lives through a line that garbles and drops 2 % of its lines, and
every move reaches its target (the full figures are `benchmarks/bench_soak.py`)."""
import pytest

from helpers.soak import random_targets, run_soak
from swiftpro_ros.sim import board
from swiftpro_ros.sim.port import Faults


def test_every_move_reaches_its_target_through_a_line_losing_and_garbling_lines(tmp_path):
    result = run_soak(tmp_path, "2 %/2 %", random_targets(30, seed=2), Faults(0.02, 0.02, seed=9))
    assert result.garbled > 0 and result.dropped > 0  # the line really was bad
    assert result.restarts == 0, "the driver died"
    assert (result.lost, result.failed, result.missed) == (0, [], [])
    assert result.reached == result.sent == 30


@pytest.mark.skipif(bool(board.missing()), reason=board.missing())
@pytest.mark.parametrize("version", ["3.2.0", "4.10.0"])
@pytest.mark.timeout(300)  # real time: twelve moves through a bad line, each lost reply waited out
def test_every_move_reaches_its_target_through_a_bad_line_on_the_firmware_itself(tmp_path, version):
    # The maker's image on the emulated board moves the arm; its replies reach the driver through
    # a line that garbles and drops 2 % of them (the figures at 2 % and 5 %: benchmarks/bench_soak.py).
    result = run_soak(tmp_path, f"{version} itself, 2 %/2 %", random_targets(12, seed=2), Faults(0.02, 0.02, seed=9),
                      firmware_version=version, emulated=True)
    assert result.garbled > 0 and result.dropped > 0
    assert result.restarts == 0, "the driver died"
    assert (result.lost, result.failed, result.missed) == (0, [], [])
    assert result.reached == result.sent == 12

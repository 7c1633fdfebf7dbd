"""The serial link's transport over a real pty: against the simulated arm, and against a scripted
far end where the exact bytes matter (the protocol's rules themselves: ``test_machine.py``)."""
from dataclasses import replace

import pytest

from helpers.scripted_port import ScriptedPort
from helpers.waiting import wait_for
from swiftpro_ros.protocol.dialects import GRBL_4, dialect_for
from swiftpro_ros.protocol.pending import CommandError, Outcome
from swiftpro_ros.protocol.transport import SerialLink
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.port import Faults, SimulatedPort


@pytest.fixture
def sim(tmp_path):
    with SimulatedPort(SimulatedArm(time_scale=5.0), tmp_path / "tty") as port:
        yield port


@pytest.fixture
def link(sim):
    link = SerialLink(str(sim.link_path), retry_period_s=0.1)
    assert link.open(wait_s=3.0)
    link.wait_for_firmware(10.0)  # the open reset the board
    yield link
    link.close()


@pytest.fixture
def scripted():
    port = ScriptedPort()
    port.links = []
    yield port
    for link in port.links:  # also when a test failed: a link left open would retry the pty's path
        link.close()
    port.close()


def open_scripted(port: ScriptedPort, dialect=None, **options) -> SerialLink:
    link = SerialLink(port.path, **options)
    port.links.append(link)
    if dialect is not None:
        link.set_dialect(dialect)
    assert link.open(wait_s=3.0)
    return link


def test_a_realtime_byte_goes_out_at_once_outside_any_line(scripted):
    link = open_scripted(scripted, GRBL_4, probe_after_s=60.0)
    link.send_realtime(b"\x18")
    scripted.write("ok\n")  # what 4.x prints for it, with no id
    query = link.send("P2203")
    assert scripted.read_line() == "\x18#1 P2203"
    scripted.write("$1 ok V4.10.0\n")
    assert query.wait(3).text_value() == "4.10.0" and link.stats.bad_lines == 0


def test_the_watcher_probes_a_silent_command_and_the_writer_sends_the_lost_query_again(scripted):
    link = open_scripted(scripted, probe_after_s=0.1)
    query = link.send("P2200")
    assert scripted.read_line() == "#1 P2200"
    assert scripted.read_line() == "#2 M2200"  # the probe, from the watcher's clock
    scripted.write("$2 ok V0\r\n")
    assert scripted.read_line() == "#3 P2200"  # after its backoff, from the writer thread
    scripted.write("$3 ok B90.00 L45.00 R30.00\r\n")
    assert query.wait(3).values()["L"] == 45.0 and link.stats.resent == 1


def test_a_board_restart_reruns_the_connect_hooks(scripted):
    link = open_scripted(scripted, GRBL_4)
    restarts = []
    link.on_connect(lambda: restarts.append(1))
    wait_for(lambda: restarts, 2.0, "the hook on an open link")
    for line in ("device name : SwiftPro", "soft ver : V4.10.0", "@1"):
        scripted.write(line + "\n")
    wait_for(lambda: link.stats.board_resets == 1 and len(restarts) == 2, 3.0, "the restart")


def test_replies_are_matched_to_their_commands_in_order(link):
    before = replace(link.stats)
    commands = [link.send("P2201"), link.send("P2203"), link.send("P2234"), link.send("P2400")]
    assert [c.wait(5).text_value() for c in commands] == ["SwiftPro", "3.2.0", "1", "0"]
    assert len({c.id for c in commands}) == 4
    assert link.stats.acknowledged - before.acknowledged == 4 and link.stats.failed == before.failed


def test_firmware_errors_end_as_rejections_said_in_words(link):
    move = link.send("G0", X=500, Y=0, Z=100)
    with pytest.raises(CommandError, match="E22 out of range / unreachable"):
        move.wait(5)
    assert move.outcome is Outcome.REJECTED
    with pytest.raises(CommandError, match="E21 parameter wrong"):
        link.request("P2206")  # without N
    assert link.stats.errors_by_code == {22: 1, 21: 1}


def test_unknown_commands_fail_with_a_reason_not_a_timeout(link):
    with pytest.raises(CommandError, match="the firmware does not know G9999"):
        link.request("G9999")
    assert link.stats.timeouts == 0


def test_never_more_than_max_in_flight_unanswered(sim):
    link = SerialLink(str(sim.link_path), max_in_flight=2)
    link.open(wait_s=3.0)
    link.wait_for_firmware(10.0)  # the open reset the board
    try:
        commands = [link.send("G0", X=200 + i % 2 * 20, Y=0, Z=100, F=6000) for i in range(6)]
        for c in commands:
            c.wait(30)
    finally:
        link.close()
    # A command is unanswered from the moment it is sent until it is answered; the number
    # unanswered can only grow when one is sent.
    unanswered = [sum(c.sent_at <= sent.sent_at < c.answered_at for c in commands) for sent in commands]
    assert max(unanswered) == 2, unanswered
    assert sim.stats.bytes_dropped == 0  # the bound keeps the firmware's receive buffer from overflowing


def test_lost_and_garbled_replies_are_asked_again_and_every_command_ends_once(tmp_path):
    faults = Faults(drop_probability=0.3, garble_probability=0.2, seed=11)
    with SimulatedPort(SimulatedArm(), tmp_path / "tty", faults=faults) as port:
        link = SerialLink(str(port.link_path), max_attempts=4)
        link.open(wait_s=3.0)
        link.wait_for_firmware(10.0)  # the open reset the board
        before, executed_before = replace(link.stats), port.stats.lines_received
        commands = [link.send("P2201", timeout_s=0.3) for _ in range(30)]
        for c in commands:
            try:
                c.wait(20)
            except CommandError:
                pass
        link.close()
        executed = port.stats.lines_received - executed_before
    outcomes = [c.outcome for c in commands]
    assert Outcome.PENDING not in outcomes  # every command ended
    ended = [getattr(link.stats, k) - getattr(before, k) for k in ("acknowledged", "failed", "rejected")]
    assert sum(ended) == 30  # and only once
    assert all(c.reply.text_value() == "SwiftPro" for c in commands if c.outcome is Outcome.ACKNOWLEDGED)
    assert link.stats.resent > before.resent and link.stats.bad_lines > before.bad_lines
    assert executed > 30  # the resends really went to the firmware
    # Half the replies are hit, yet four sends get nearly every query through.
    assert outcomes.count(Outcome.ACKNOWLEDGED) >= 25
    assert all("already sent 4 times" in c.reason for c in commands if c.outcome is Outcome.FAILED)


def test_a_dropped_port_fails_waiting_commands_at_once_then_reconnects_and_reruns_hooks(sim):
    link = SerialLink(str(sim.link_path), retry_period_s=0.1)
    events, hooks = [], []
    link.on_connection_change(lambda connected, message: events.append((connected, message)))
    link.on_connect(lambda: hooks.append(link.request("P2201").text_value()))
    link.open(wait_s=3.0)
    link.wait_for_firmware(10.0)  # the open reset the board
    wait_for(lambda: hooks, 3.0, "the connect hook")
    move = link.send("G0", X=250, Y=0, Z=100, F=600, timeout_s=30)  # a slow move holds the firmware
    wait_for(sim.arm.is_moving, 3.0, "the slow move under way")
    assert not move.done()
    sim.unplug(for_seconds=0.5)
    with pytest.raises(CommandError, match="serial link lost"):
        move.wait(5)
    failed_now = link.send("P2201")
    assert failed_now.outcome is Outcome.FAILED and "not connected" in failed_now.reason
    wait_for(lambda: link.connected, 5.0, "the reconnection")
    wait_for(lambda: len(hooks) == 2, 3.0, "the connect hook after reconnecting")
    assert link.request("P2203").text_value() == "3.2.0"
    link.close()
    assert [connected for connected, _ in events] == [True, False, True]
    assert "lost" in events[1][1] and "reconnected" in events[2][1]
    assert link.stats.disconnects == 1 and link.stats.reconnects == 1


def test_open_of_a_missing_port_keeps_retrying_with_a_reason(tmp_path):
    link = SerialLink(str(tmp_path / "absent"), retry_period_s=0.05)
    assert not link.open(wait_s=0.3)
    assert "cannot open" in link.stats.last_error
    command = link.send("P2201")
    assert command.outcome is Outcome.FAILED and "not connected" in command.reason
    link.close()


def test_on_4x_a_move_sent_without_an_id_is_written_bare_and_its_reply_is_no_bad_line(tmp_path):
    version = "4.10.0"  # 3.x would lose such lines (the test below)
    with SimulatedPort(SimulatedArm(time_scale=5.0), tmp_path / "tty", firmware=version) as port:
        link = SerialLink(str(port.link_path), retry_period_s=0.1)
        assert link.open(wait_s=3.0)
        link.wait_for_firmware(10.0)
        link.set_dialect(dialect_for(version))
        port.line_log = []
        before = replace(link.stats)
        moves = [link.send_untracked("G0", X=200 + k, Y=0, Z=150, F=6000) for k in range(3)]
        last = link.send("G0", 30.0, X=204, Y=0, Z=150, F=6000)
        last.wait(30.0)
        assert [m.outcome for m in moves] == [Outcome.SENT] * 3 and moves[0].wait(0) is None
        assert [line for _, line in port.line_log][:3] == [m.line for m in moves]
        assert all(not m.line.startswith("#") for m in moves)
        wait_for(lambda: link.machine.untracked_unanswered == 0, 5.0, "the bare replies of the three")
        assert link.stats.bad_lines == before.bad_lines and link.stats.failed == before.failed
        link.close()


def test_only_moves_are_sent_without_an_id_and_never_to_3x(link):
    with pytest.raises(ValueError, match="only moves"):
        link.send_untracked("M2231", V=1)
    link.set_dialect(dialect_for("3.2.0"))
    with pytest.raises(ValueError, match="loses lines sent without flow control"):
        link.send_untracked("G0", X=200, Y=0, Z=150, F=6000)


def test_a_restart_banner_behind_a_line_the_reset_cut_short_is_still_a_restart(link):
    # Seen on 3.2.0 itself: a reset while "$19 ok" was going out left it without its line end.
    resets, bad = link.stats.board_resets, link.stats.bad_lines
    link.handle_line("$19 okstart")
    assert link.stats.board_resets == resets + 1 and link.stats.bad_lines == bad + 1
    link.handle_line("@3 X200.00 Y0.00 Z150.00 start")  # not a line the protocol could end so
    assert link.stats.board_resets == resets + 2


def test_the_boot_after_opening_the_port_is_said_as_such_and_a_restart_later_as_a_warning(sim, caplog):
    import logging

    caplog.set_level(logging.INFO, logger="swiftpro_ros.link")
    link = SerialLink(str(sim.link_path), retry_period_s=0.1)
    try:
        assert link.open(wait_s=3.0)
        link.wait_for_firmware(10.0)
        wait_for(lambda: link.stats.board_resets == 1, 5.0, "the open's boot banner")
        said = [(r.levelno, r.getMessage()) for r in caplog.records if r.getMessage().startswith("the arm's board")]
        assert said == [(logging.INFO, "the arm's board started (opening its port resets it): its settings follow")]
        caplog.clear()
        sim.reset_board()  # the reset button, or the power dipped
        wait_for(lambda: link.stats.board_resets == 2, 5.0, "the restart's banner")
        said = [(r.levelno, r.getMessage()) for r in caplog.records if r.getMessage().startswith("the arm's board")]
        assert len(said) == 1 and said[0][0] == logging.WARNING and "restarted by itself" in said[0][1]
    finally:
        link.close()

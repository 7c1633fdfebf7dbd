"""A bad line never ends a command silently or twice: exact reply sequences on a real pty."""
import pytest
from helpers.scripted_port import ScriptedPort

from swiftpro_ros.protocol.pending import CommandError, Outcome

from swiftpro_ros.protocol.transport import SerialLink


@pytest.fixture
def port():
    scripted = ScriptedPort()
    scripted.links = []
    yield scripted
    for link in scripted.links:  # also when a test failed: a link left open would retry the pty's path
        link.close()
    scripted.close()


def open_link(port: ScriptedPort, **options) -> SerialLink:
    options.setdefault("probe_after_s", 60.0)  # no probe unless a test is about probes
    link = SerialLink(port.path, **options)
    port.links.append(link)
    assert link.open(wait_s=3.0)
    return link


def test_a_reply_missing_a_field_is_malformed_and_the_query_is_asked_again(port):
    link = open_link(port)
    command = link.send("P2200")
    assert port.read_line() == "#1 P2200"
    port.write("$1 ok B90.00 L9$.00 R40.00\r\n")  # one character lost on the cable
    assert port.read_line() == "#2 P2200"
    port.write("$2 ok B90.00 L91.00 R40.00\r\n")
    assert command.wait(3).values() == {"B": 90.0, "L": 91.0, "R": 40.0}
    assert (link.stats.malformed, link.stats.resent, link.stats.acknowledged) == (1, 1, 1)
    link.close()


def test_a_relative_move_whose_reply_is_lost_fails_saying_it_may_have_run_and_is_not_sent_again(port):
    link = open_link(port, probe_after_s=0.1)
    move = link.send("G2204", X=10, Y=0, Z=0, F=1000)
    assert port.read_line() == "#1 G2204 X10 Y0 Z0 F1000"
    assert port.read_line() == "#2 M2200"  # the probe behind the silent command
    port.write("$2 ok V0\r\n")
    with pytest.raises(CommandError, match="not safe to repeat"):
        move.wait(3)
    assert move.maybe_ran and move.outcome is Outcome.FAILED
    assert link.stats.timeouts == 0  # the probe's reply told, not a timeout
    with pytest.raises(TimeoutError):
        port.read_line(timeout_s=0.3)  # and nothing was sent again
    link.close()


def test_an_absolute_move_is_sent_again_only_while_no_later_move_was_sent(port):
    link = open_link(port, probe_after_s=1.0)  # long enough that no probe joins before the script answers
    first, second = link.send("G0", X=200, Y=0, Z=100), link.send("G0", X=220, Y=0, Z=100)
    assert port.read_line() == "#1 G0 X200 Y0 Z100"
    assert port.read_line() == "#2 G0 X220 Y0 Z100"
    port.write("$2 ok\r\n")  # the first reply was lost: resending it now would undo the second move
    with pytest.raises(CommandError, match="a later command undoing motion was already sent"):
        first.wait(3)
    assert second.wait(3).accepted
    third = link.send("G0", X=240, Y=0, Z=100)
    assert port.read_line() == "#3 G0 X240 Y0 Z100"
    assert port.read_line() == "#4 M2200"
    port.write("$4 ok V0\r\n")  # the third's reply is lost too, but nothing came after it
    assert port.read_line() == "#5 G0 X240 Y0 Z100"
    port.write("$5 ok\r\n")
    assert third.wait(3).accepted and third.attempts == 2
    assert link.stats.timeouts == 0  # both losses were known from the replies that followed
    link.close()


def test_a_late_reply_ends_its_command_once_and_the_reply_to_the_resend_is_ignored(port):
    link = open_link(port, probe_after_s=60.0)
    command = link.send("P2203", timeout_s=0.2)
    assert port.read_line() == "#1 P2203"
    assert port.read_line() == "#2 P2203"  # timed out, asked again
    port.write("$1 ok V3.2.0\r\n$2 ok V3.2.0\r\n")
    assert command.wait(3).text_value() == "3.2.0"
    follow_up = link.send("P2234")
    assert port.read_line() == "#3 P2234"
    port.write("$3 ok V1\r\n")
    assert follow_up.wait(3).text_value() == "1"
    # $1 came after its id was given up (it ends the command), $2 after the command had ended.
    assert link.stats.acknowledged == 2 and link.stats.late_replies == 2 and link.stats.bad_lines == 0
    link.close()


def test_a_report_printed_into_a_reply_is_taken_out_and_the_reply_mended(port):
    link = open_link(port)
    reports = []
    link.on_report(reports.append)
    command = link.send("P2200")
    assert port.read_line() == "#1 P2200"
    # 3.2.0 prints @9 from the stepper interrupt, wherever the main loop's output is.
    port.write("$1 ok B90.00 L@9 V0\r\n91.00 R40.00\r\n")
    assert command.wait(3).values() == {"B": 90.0, "L": 91.0, "R": 40.0}
    assert [r.line() for r in reports] == ["@9 V0"] and link.stats.spliced == 1
    link.close()


def test_a_reply_that_is_only_garbled_is_not_mistaken_for_a_spliced_report(port):
    link = open_link(port)
    command = link.send("P2200")
    assert port.read_line() == "#1 P2200"
    port.write("$1 ok B90.00 L@0.00 R40.00\r\n")
    assert port.read_line() == "#2 P2200"
    port.write("$2 ok B90.00 L90.00 R40.00\r\n")
    assert command.wait(3).values()["L"] == 90.0 and link.stats.spliced == 0
    link.close()

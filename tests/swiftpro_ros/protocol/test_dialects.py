"""Speaking 4.x: replies in order per class, its odd lines (a bare id, text before a reply, `@1`,
`E23` without an id), its probe and its realtime stop; exact sequences on a real pty."""
import numpy as np
import pytest
from helpers.scripted_port import ScriptedPort
from helpers.waiting import wait_for

from swiftpro_ros.kinematics import firmware, firmware_v4
from swiftpro_ros.protocol.dialects import GRBL_4, MARLIN_3, dialect_for
from swiftpro_ros.protocol.pending import CommandError, Outcome
from swiftpro_ros.protocol.transport import SerialLink


@pytest.fixture
def port():
    scripted = ScriptedPort()
    scripted.links = []
    yield scripted
    for link in scripted.links:  # a link left open would retry the pty's path, which a later test reuses
        link.close()
    scripted.close()


def open_4x(port: ScriptedPort, **options) -> SerialLink:
    options.setdefault("probe_after_s", 60.0)
    link = SerialLink(port.path, **options)
    port.links.append(link)
    link.set_dialect(GRBL_4)
    assert link.open(wait_s=3.0)
    return link


def test_the_version_names_the_dialect():
    assert dialect_for("3.2.0") is MARLIN_3
    assert dialect_for("V4.10.0") is GRBL_4 and dialect_for("4.10.0") is GRBL_4
    with pytest.raises(ValueError, match="unknown firmware generation"):
        dialect_for("9.0")


def test_each_dialect_carries_its_firmware_s_kinematics_and_way_of_stopping():
    assert MARLIN_3.kinematics is firmware and GRBL_4.kinematics is firmware_v4
    # the two generations put one pose at different points: the driver must take the dialect's
    pose = (90.0, 60.0, 30.0)
    assert np.linalg.norm(np.ravel(firmware.fk(*pose)) - np.ravel(firmware_v4.fk(*pose))) > 0.5  # 0.8 mm in z
    assert MARLIN_3.realtime_stop is None and "M2000" not in MARLIN_3.unsupported  # 3.x: M2000, urgent
    assert GRBL_4.realtime_stop == b"\x18" and "M2000" in GRBL_4.unsupported
    assert MARLIN_3.straight_moves and not GRBL_4.straight_moves
    assert GRBL_4.move_replies_at_idle and not MARLIN_3.move_replies_at_idle  # 4.x streams without ids


def test_a_query_answered_before_a_move_does_not_make_the_move_lost(port):
    link = open_4x(port)
    move = link.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    query = link.send("P2220")
    assert port.read_line() == "#1 G0 X200 Y0 Z100 F30"
    assert port.read_line() == "#2 P2220"
    port.write("$2 ok X200.0000 Y0.0000 Z100.0000\n")  # 4.x answers P at once, G0 when idle
    assert query.wait(3).values()["X"] == 200.0
    assert not move.done()
    port.write("$1 ok\n")
    move.wait(3)
    assert link.stats.resent == 0


def test_on_3x_the_same_sequence_proves_the_move_lost(port):
    link = SerialLink(port.path, probe_after_s=60.0)
    port.links.append(link)
    assert link.open(wait_s=3.0)
    move = link.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    link.send("P2220")
    port.read_line(), port.read_line()
    port.write("$2 ok X200.00 Y0.00 Z100.00\r\n")
    assert port.read_line() == "#3 G0 X200 Y0 Z100 F30"  # in-order firmware: #1's reply was lost
    port.write("$3 ok\r\n")
    move.wait(3)
    assert link.stats.resent == 1
    link.close()


def test_text_printed_before_a_reply_is_cut_off(port):
    link = open_4x(port)
    pump = link.send("P2231")
    assert port.read_line() == "#1 P2231"
    port.write("value:123      value2:456$1 ok V1\n")  # get_pump_status prints with no line end
    assert pump.wait(3).text_value() == "1"
    link.close()


def test_a_bare_id_is_a_rejection(port):
    link = open_4x(port)
    move = link.send("G0", X=200, Y=0, Z=100)
    port.read_line()
    port.write("$1\n")  # a G-code error (here: no feed rate yet) has no code in 4.x
    with pytest.raises(CommandError, match="without an error code"):
        move.wait(3)
    assert move.outcome is Outcome.REJECTED
    link.close()


def test_a_full_command_queue_loses_the_newest_move_which_is_sent_again(port):
    link = open_4x(port)
    move = link.send("G0", X=200, Y=0, Z=100, F=30)
    assert port.read_line() == "#1 G0 X200 Y0 Z100 F30"
    port.write("E23 buffer full\r\n")
    assert port.read_line() == "#2 G0 X200 Y0 Z100 F30"
    port.write("$2 ok\n")
    move.wait(3)
    link.close()


def test_the_4x_start_line_is_a_board_restart(port):
    link = open_4x(port)
    restarts = []
    link.on_connect(lambda: restarts.append(1))
    wait_for(lambda: restarts, 2.0, "the hook on an open link")
    for line in ("device name : SwiftPro", "soft ver : V4.10.0", "@1"):
        port.write(line + "\n")
    wait_for(lambda: link.stats.board_resets == 1 and len(restarts) == 2, 3.0, "the restart")
    assert link.stats.bad_lines == 0 and link.stats.reports == 0
    link.close()


def test_the_4x_probe_is_a_query_and_only_for_queries(port):
    link = open_4x(port, probe_after_s=0.1)
    move = link.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    port.read_line()
    with pytest.raises(TimeoutError):
        port.read_line(0.5)  # a move's reply waits for the motion: no probe can tell it lost
    query = link.send("P2220")
    assert port.read_line() == "#2 P2220"
    assert port.read_line() == "#3 P2203"  # the probe behind the silent query
    port.write("$3 ok V4.10.0\n")
    assert port.read_line() == "#4 P2220"  # #2's reply was lost
    port.write("$4 ok X1 Y2 Z3\n$1 ok\n")
    assert query.wait(3).values()["Z"] == 3.0
    move.wait(3)
    link.close()


def test_a_realtime_byte_goes_out_at_once_and_its_bare_ok_is_no_bad_line(port):
    link = open_4x(port)
    link.send_realtime(b"\x18")
    port.write("ok\n")  # what 4.x prints for it, with no id
    query = link.send("P2203")
    assert port.read_line() == "\x18#1 P2203"  # the byte went out ahead, outside any line
    port.write("$1 ok V4.10.0\n")
    query.wait(3)
    assert link.stats.bad_lines == 0
    link.close()


def test_a_report_cut_in_just_before_a_line_end_leaves_both_replies_whole(port):
    link = SerialLink(port.path, probe_after_s=60.0)
    port.links.append(link)
    assert link.open(wait_s=3.0)
    first, second = link.send("P2203"), link.send("P2231")
    port.read_line(), port.read_line()
    port.write("$1 ok V3.2.0@9 V0\r\n\r\n$2 ok V1\r\n")  # the interrupt printed just before the CR
    assert first.wait(3).text_value() == "3.2.0" and second.wait(3).text_value() == "1"
    assert link.stats.spliced == 1 and link.stats.resent == 0


def test_the_4x_stop_byte_makes_earlier_moves_unsafe_to_resend(port):
    link = open_4x(port)
    move = link.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    port.read_line()
    link.send_realtime(b"\x18", undoes=("motion",))
    port.write("$1 o%\n")  # the move's reply garbled
    with pytest.raises(CommandError, match="a later command undoing motion"):
        move.wait(3)


def test_on_3x_an_unknown_line_that_is_a_fragment_fails_no_command_in_flight(port):
    # After a reset the fresh board can get the tail of a line cut short and echo it as unknown:
    # it names the G0 code, but it is no command in flight (it had failed the next G0 sent).
    link = SerialLink(port.path, probe_after_s=60.0)
    port.links.append(link)
    assert link.open(wait_s=3.0)
    move = link.send("G0", 30.0, X=205.77, Y=20.05, Z=91.07, F=3000)
    assert port.read_line() == "#1 G0 X205.77 Y20.05 Z91.07 F3000"
    port.write('echo:Unknown command: "G0 X191.75?12 Y2.6491"\n')
    port.write("$1 ok \r\n")
    move.wait(3)
    assert link.stats.bad_lines == 1


def test_on_3x_a_line_echoed_inside_another_was_merged_and_goes_again_and_one_echoed_alone_is_unknown(port):
    link = SerialLink(port.path, probe_after_s=60.0)
    port.links.append(link)
    assert link.open(wait_s=3.0)
    move = link.send("G0", 30.0, X=200, Y=0, Z=100, F=3000)
    assert port.read_line() == "#1 G0 X200 Y0 Z100 F3000"
    port.write('echo:Unknown command: "G0 X19#1 G0 X200 Y0 Z100 F3000"\n')  # a lost line end before it
    assert port.read_line() == "#2 G0 X200 Y0 Z100 F3000"  # it did not run: sent again
    port.write("$2 ok \r\n")
    move.wait(3)
    unknown = link.send("M9999")
    assert port.read_line() == "#3 M9999"
    port.write('echo:Unknown command: "M9999"\n')
    with pytest.raises(CommandError, match="does not know M9999"):
        unknown.wait(3)

"""The protocol machine speaking 4.x (``GRBL_4``): replies in order per class, its odd lines (a bare
id, text before a reply, `@1`, `E23` without an id), its probe, its realtime bytes, its reply
slots; scripted line sequences on a fake clock."""
from helpers.machine_script import MachineScript
from swiftpro_ros.protocol.dialects import GRBL_4
from swiftpro_ros.protocol.machine import HOLD_ACK, REALTIME_ACK_S, RESEND_BACKOFF_S
from swiftpro_ros.protocol.pending import Outcome


def four(**options) -> MachineScript:
    return MachineScript(GRBL_4, **options)


def test_a_query_answered_before_a_move_does_not_make_the_move_lost():
    script = four()
    move = script.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    query = script.send("P2220")
    assert script.lines() == ["#1 G0 X200 Y0 Z100 F30", "#2 P2220"]
    script.arm_says("$2 ok X200.0000 Y0.0000 Z100.0000")  # 4.x answers P at once, G0 when idle
    assert query.reply.values()["X"] == 200.0 and move.outcome is Outcome.PENDING
    script.arm_says("$1 ok")
    assert move.outcome is Outcome.ACKNOWLEDGED and script.stats.resent == 0


def test_on_3x_the_same_sequence_proves_the_move_lost():
    script = MachineScript()
    move = script.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    script.send("P2220")
    script.arm_says("$2 ok X200.00 Y0.00 Z100.00")
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines()[-1] == "#3 G0 X200 Y0 Z100 F30"  # in-order firmware: #1's reply was lost
    script.arm_says("$3 ok")
    assert move.outcome is Outcome.ACKNOWLEDGED and script.stats.resent == 1


def test_text_printed_before_a_reply_is_cut_off():
    script = four()
    pump = script.send("P2231")
    script.arm_says("value:123      value2:456$1 ok V1")  # get_pump_status prints with no line end
    assert pump.reply.text_value() == "1"


def test_a_bare_id_is_a_rejection():
    script = four()
    move = script.send("G0", X=200, Y=0, Z=100)
    script.arm_says("$1")  # a G-code error (here: no feed rate yet) has no code in 4.x
    assert move.outcome is Outcome.REJECTED and "without an error code" in move.reason


def test_a_full_command_queue_loses_the_newest_move_which_is_sent_again():
    script = four()
    move = script.send("G0", X=200, Y=0, Z=100, F=30)
    script.arm_says("E23 buffer full")
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#1 G0 X200 Y0 Z100 F30", "#2 G0 X200 Y0 Z100 F30"]
    script.arm_says("$2 ok")
    assert move.outcome is Outcome.ACKNOWLEDGED
    assert script.machine.reply_slots.taken == 1  # the refused line took no slot


def test_the_4x_start_line_is_a_board_restart_and_its_banner_lines_no_bad_lines():
    script = four()
    script.arm_says("device name : SwiftPro", "soft ver : V4.10.0", "@1")
    assert script.stats.board_resets == 1 and script.restarts == [True]
    assert script.stats.bad_lines == 0 and script.stats.reports == 0


def test_the_4x_probe_is_a_query_and_only_for_queries():
    script = four(probe_after_s=0.1)
    move = script.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    script.elapse(0.5)
    assert script.lines() == ["#1 G0 X200 Y0 Z100 F30"]  # a move's reply waits for the motion: no probe tells
    query = script.send("P2220")
    script.elapse(0.12)
    assert script.lines() == ["#2 P2220", "#3 P2203"]  # the probe behind the silent query
    script.arm_says("$3 ok V4.10.0")
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#4 P2220"]  # #2's reply was lost
    script.arm_says("$4 ok X1 Y2 Z3", "$1 ok")
    assert query.reply.values()["Z"] == 3.0 and move.outcome is Outcome.ACKNOWLEDGED


def test_a_realtime_byte_s_bare_ok_is_no_bad_line_and_no_reply_to_a_line_without_an_id():
    script = four()
    stream = [script.send_untracked("G0", X=200 + k, Y=0, Z=100, F=30) for k in range(2)]
    assert all(c.outcome is Outcome.SENT for c in stream) and script.machine.untracked_unanswered == 2
    script.realtime()
    script.arm_says("ok")  # the byte's, printed from the interrupt ahead of the main loop's replies
    assert script.machine.untracked_unanswered == 2 and script.stats.bad_lines == 0
    script.arm_says("ok", "ok")
    assert script.machine.untracked_unanswered == 0 and script.machine.untracked_replies == 2


def test_a_realtime_byte_s_ok_not_come_within_its_time_is_not_waited_for():
    script = four()
    script.send_untracked("G0", X=200, Y=0, Z=100, F=30)
    script.realtime()
    script.elapse(REALTIME_ACK_S + 0.05)  # 0x18's ok does not always come
    script.arm_says("ok")
    assert script.machine.untracked_replies == 1


def test_a_feed_hold_s_answer_is_taken_as_its_acknowledgement_not_a_report():
    script = four()
    script.realtime()
    script.arm_says(HOLD_ACK)
    assert script.reports == [] and script.stats.bad_lines == 0
    script.arm_says(HOLD_ACK)  # one not expected: the motion report it says
    assert [r.line() for r in script.reports] == ["@9 V0"] and script.stats.spliced == 1


def test_the_4x_stop_byte_makes_earlier_moves_unsafe_to_resend():
    script = four()
    move = script.send("G0", 30.0, X=200, Y=0, Z=100, F=30)
    script.realtime(undoes=("motion",))
    script.arm_says("$1 o%")  # the move's reply garbled
    assert move.outcome is Outcome.FAILED and "a later command undoing motion" in move.reason


def test_the_reply_slots_count_every_g_and_m_line_taken_and_every_slot_printed():
    script = four()
    for k in range(3):
        script.send_untracked("G0", X=200 + k, Y=0, Z=100, F=30)
    pump = script.send("M2231", V=1)
    query = script.send("P2203")
    slots = script.machine.reply_slots
    assert slots.taken == 4  # P is answered at once and takes no slot
    assert (pump.line, query.line) == ("#1 M2231 V1", "#2 P2203")  # lines without an id take none
    script.arm_says("$2 ok V4.10.0", "ok", "ok", "ok", "$1 ok")
    assert query.outcome is pump.outcome is Outcome.ACKNOWLEDGED
    assert slots.printed == 4 and slots.in_step()
    script.send_untracked("G0", X=210, Y=0, Z=100, F=30)
    script.arm_says(" ok")  # a reply appended to a slot's kept text: it printed no slot of its own
    assert script.machine.untracked_unanswered == 0 and slots.printed == 4 and not slots.in_step()


def test_a_restart_empties_the_reply_slots_and_forgets_the_replies_to_lines_without_an_id():
    script = four()
    script.send_untracked("G0", X=200, Y=0, Z=100, F=30)
    script.arm_says("@1")
    assert script.machine.untracked_unanswered == 0 and script.machine.reply_slots.taken == 0

"""The link's protocol machine on scripted line sequences and a fake clock: a bad line never ends a
command silently or twice, what is safe goes again, the byte budget, the probes, the restarts."""
import pytest

from helpers.machine_script import MachineScript
from swiftpro_ros.protocol.machine import MAX_PROBES, RESEND_BACKOFF_S, LinkMachine
from swiftpro_ros.protocol.pending import Outcome
from swiftpro_ros.protocol.transport import WATCH_PERIOD_S as WATCH  # a timeout is seen within one tick


def test_replies_end_their_commands_in_order_with_their_values():
    script = MachineScript()
    angles, version = script.send("P2200"), script.send("P2203")
    assert script.lines() == ["#1 P2200", "#2 P2203"]
    script.arm_says("$1 ok B90.00 L45.00 R30.00", "$2 ok V3.2.0")
    assert angles.reply.values() == {"B": 90.0, "L": 45.0, "R": 30.0} and version.reply.text_value() == "3.2.0"
    assert script.ended == [angles, version] and script.stats.acknowledged == 2


def test_a_reply_missing_a_field_is_malformed_and_the_query_is_asked_again():
    script = MachineScript()
    command = script.send("P2200")
    assert script.lines() == ["#1 P2200"]
    script.arm_says("$1 ok B90.00 L9$.00 R40.00")  # one character lost on the cable
    assert script.lines() == []  # not before its backoff
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#2 P2200"]
    script.arm_says("$2 ok B90.00 L91.00 R40.00")
    assert command.reply.values() == {"B": 90.0, "L": 91.0, "R": 40.0}
    assert (script.stats.malformed, script.stats.resent, script.stats.acknowledged) == (1, 1, 1)


def test_a_relative_move_whose_reply_is_lost_fails_saying_it_may_have_run_and_is_not_sent_again():
    script = MachineScript(probe_after_s=0.1)
    move = script.send("G2204", X=10, Y=0, Z=0, F=1000)
    script.elapse(0.1)
    assert script.lines() == ["#1 G2204 X10 Y0 Z0 F1000", "#2 M2200"]  # the probe behind the silent command
    script.arm_says("$2 ok V0")
    assert move.outcome is Outcome.FAILED and move.maybe_ran and "not safe to repeat" in move.reason
    assert script.stats.timeouts == 0  # the probe's reply told, not a timeout
    script.elapse(1.0)
    assert script.lines() == []  # and nothing was sent again


def test_an_absolute_move_is_sent_again_only_while_no_later_move_was_sent():
    script = MachineScript()
    first, second = script.send("G0", X=200, Y=0, Z=100), script.send("G0", X=220, Y=0, Z=100)
    assert script.lines() == ["#1 G0 X200 Y0 Z100", "#2 G0 X220 Y0 Z100"]
    script.arm_says("$2 ok")  # the first reply was lost: resending it now would undo the second move
    assert first.outcome is Outcome.FAILED and "a later command undoing motion was already sent" in first.reason
    assert second.outcome is Outcome.ACKNOWLEDGED
    script.machine.probe_after_s = 0.25
    third = script.send("G0", X=240, Y=0, Z=100)
    script.elapse(0.25)
    assert script.lines() == ["#3 G0 X240 Y0 Z100", "#4 M2200"]
    script.arm_says("$4 ok V0")  # the third's reply is lost too, but nothing came after it
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#5 G0 X240 Y0 Z100"]
    script.arm_says("$5 ok")
    assert third.outcome is Outcome.ACKNOWLEDGED and third.attempts == 2
    assert script.stats.timeouts == 0  # both losses were known from the replies that followed


def test_a_late_reply_ends_its_command_once_and_the_reply_to_the_resend_is_ignored():
    script = MachineScript()
    command = script.send("P2203", timeout_s=0.2)
    script.elapse(0.2 + WATCH + RESEND_BACKOFF_S)
    assert script.lines() == ["#1 P2203", "#2 P2203"]  # timed out, asked again
    script.arm_says("$1 ok V3.2.0", "$2 ok V3.2.0")
    assert command.reply.text_value() == "3.2.0" and command.outcome is Outcome.ACKNOWLEDGED
    follow_up = script.send("P2234")
    assert script.lines() == ["#3 P2234"]
    script.arm_says("$3 ok V1")
    assert follow_up.reply.text_value() == "1"
    # $1 came after its id was given up (it ends the command), $2 after the command had ended.
    assert script.stats.acknowledged == 2 and script.stats.late_replies == 2 and script.stats.bad_lines == 0


def test_a_report_printed_into_a_reply_is_taken_out_and_the_reply_mended():
    script = MachineScript()
    command = script.send("P2200")
    # 3.2.0 prints @9 from the stepper interrupt, wherever the main loop's output is.
    script.arm_says("$1 ok B90.00 L@9 V0", "91.00 R40.00")
    assert command.reply.values() == {"B": 90.0, "L": 91.0, "R": 40.0}
    assert [r.line() for r in script.reports] == ["@9 V0"] and script.stats.spliced == 1


def test_a_reply_that_is_only_garbled_is_not_mistaken_for_a_spliced_report():
    script = MachineScript()
    command = script.send("P2200")
    script.arm_says("$1 ok B90.00 L@0.00 R40.00")
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#1 P2200", "#2 P2200"]
    script.arm_says("$2 ok B90.00 L90.00 R40.00")
    assert command.reply.values()["L"] == 90.0 and script.stats.spliced == 0


def test_a_report_cut_in_just_before_a_line_end_leaves_both_replies_whole():
    script = MachineScript()
    first, second = script.send("P2203"), script.send("P2231")
    script.arm_says("$1 ok V3.2.0@9 V0", "", "$2 ok V1")  # the interrupt printed just before the CR
    assert first.reply.text_value() == "3.2.0" and second.reply.text_value() == "1"
    assert script.stats.spliced == 1 and script.stats.resent == 0


def test_firmware_errors_end_as_rejections_counted_by_code():
    script = MachineScript()
    move = script.send("G0", X=500, Y=0, Z=100)
    script.arm_says("$1 ok E22")
    assert move.outcome is Outcome.REJECTED and "E22" in move.reason and script.stats.errors_by_code == {22: 1}


def test_each_resend_waits_twice_as_long_and_a_query_is_sent_at_most_max_attempts_times():
    script = MachineScript(max_attempts=3)
    command = script.send("P2203", timeout_s=0.1)
    sent_at = []
    for _ in range(200):
        script.elapse(0.01)
        sent_at += [script.now] * len(script.lines())
    assert len(sent_at) == 3 and command.outcome is Outcome.FAILED and "already sent 3 times" in command.reason
    gaps = [b - a for a, b in zip(sent_at, sent_at[1:])]
    # each send's timeout, then the backoff: 0.02 s, then 0.04 s (within a tick of the watcher)
    assert gaps[0] == pytest.approx(0.1 + RESEND_BACKOFF_S, abs=WATCH)
    assert gaps[1] == pytest.approx(0.1 + 2 * RESEND_BACKOFF_S, abs=WATCH)
    assert command.maybe_ran  # a query that timed out 3 times: the arm may have run it (it is harmless)


def test_a_command_s_deadline_starts_when_the_one_ahead_of_it_is_answered():
    script = MachineScript(max_in_flight=2)
    move = script.send("G0", timeout_s=1.0, X=200, Y=0, Z=100)
    query = script.send("P2203", timeout_s=0.5)
    script.elapse(0.9)
    script.arm_says("$1 ok")  # the move took 0.9 s: the query behind it has not used its 0.5 s yet
    script.elapse(0.3)
    assert query.outcome is Outcome.PENDING and move.outcome is Outcome.ACKNOWLEDGED
    script.arm_says("$2 ok V3.2.0")
    assert query.outcome is Outcome.ACKNOWLEDGED and script.stats.timeouts == 0


def test_never_more_than_max_in_flight_unanswered_and_each_answer_lets_the_next_go():
    script = MachineScript(max_in_flight=2)
    commands = [script.send("G2202", N=3, V=90 + k, F=1000) for k in range(5)]
    assert len(script.lines()) == 2
    for k in range(5):
        script.arm_says(f"${k + 1} ok")
        assert len(script.machine.in_flight()) <= 2
    assert [c.outcome for c in commands] == [Outcome.ACKNOWLEDGED] * 5


def test_on_3x_a_line_waits_while_the_lines_in_flight_could_fill_the_receive_buffer():
    # 3.2.0 reads nothing while a report holds its loop: every line in flight may wait unread in its
    # 64 bytes, the oldest too until it has been in flight OLDEST_TAKEN_AFTER_S.
    script = MachineScript(max_in_flight=4)
    for k in range(3):
        script.send("G0", X=200.25 + k, Y=-10.25, Z=100.25, F=3000)  # 31-byte lines
    assert script.lines() == ["#1 G0 X200.25 Y-10.25 Z100.25 F3000"]  # a second would not fit beside the first
    script.elapse(0.2)
    assert script.lines() == ["#2 G0 X201.25 Y-10.25 Z100.25 F3000"]  # the oldest is surely taken by now
    script.arm_says("$1 ok")
    assert script.lines() == []  # #2 is now the oldest, not yet taken
    script.elapse(0.2)
    assert script.lines() == ["#3 G0 X202.25 Y-10.25 Z100.25 F3000"]


def test_a_stop_calls_off_the_queued_moves_and_goes_ahead_of_everything_queued():
    script = MachineScript(max_in_flight=1)
    running = script.send("G0", X=200, Y=0, Z=100)
    queued = [script.send("G0", X=210 + k, Y=0, Z=100) for k in range(3)]
    query = script.send("P2203")
    stop = script.send("M2000", urgent=True)
    assert script.lines() == ["#1 G0 X200 Y0 Z100", "#2 M2000"]  # beyond max_in_flight
    assert all(c.outcome is Outcome.FAILED and "called off" in c.reason for c in queued)
    assert query.outcome is Outcome.PENDING  # not motion: still to go
    script.arm_says("$1 ok", "$2 ok")
    assert running.outcome is stop.outcome is Outcome.ACKNOWLEDGED
    assert script.lines() == ["#3 P2203"]


def test_a_lost_port_fails_everything_waiting_at_once_and_nothing_is_taken_until_it_is_back():
    script = MachineScript(max_in_flight=1)
    sent, queued = script.send("G0", X=200, Y=0, Z=100), script.send("P2203")
    script.machine.port_lost("unplugged", script.now)
    assert {c.outcome for c in (sent, queued)} == {Outcome.FAILED}
    assert all("serial link lost (unplugged)" in c.reason for c in (sent, queued))
    later = script.send("P2203")
    assert later.outcome is Outcome.FAILED and "not connected" in later.reason
    script.machine.port_opened(script.now)
    assert script.send("P2203").line == "#2 P2203"  # #1's id is free again, #2 was never written


def test_a_restart_resends_the_queries_in_flight_and_fails_the_moves_saying_they_may_have_run():
    script = MachineScript(max_in_flight=3)
    move, angles = script.send("G0", X=200, Y=0, Z=100), script.send("P2200")
    assert script.lines() == ["#1 G0 X200 Y0 Z100", "#2 P2200"]
    script.arm_says("start")  # the port's open reset the board: its banner
    assert move.outcome is Outcome.FAILED and move.maybe_ran and "restarted while it ran" in move.reason
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#3 P2200"]
    script.arm_says("start")  # and later it restarted by itself
    script.elapse(2 * RESEND_BACKOFF_S)
    assert script.lines() == ["#4 P2200"] and script.restarts == [True, False]
    script.arm_says("$4 ok B90.00 L45.00 R30.00")
    assert angles.outcome is Outcome.ACKNOWLEDGED and angles.attempts == 3


def test_a_line_the_reset_cut_short_before_its_banner_is_a_restart():
    script = MachineScript()
    move = script.send("G0", X=200, Y=0, Z=100)
    script.arm_says("$1 okstart")  # seen on the firmware itself
    assert script.stats.board_resets == 1 and move.outcome is Outcome.FAILED and move.maybe_ran


def test_a_move_presumed_done_frees_its_place_and_a_late_reply_to_it_changes_nothing():
    script = MachineScript(max_in_flight=1)
    move = script.send("G0", X=200, Y=0, Z=100)
    query = script.send("P2203")
    assert script.lines() == ["#1 G0 X200 Y0 Z100"]
    script.machine.presume_done(move, "the arm stands at its end", script.now)
    script._flush()
    assert move.outcome is Outcome.ACKNOWLEDGED and move.reply is None and script.stats.presumed == 1
    assert script.lines() == ["#2 P2203"]
    script.arm_says("$1 ok", "$2 ok V3.2.0")
    assert query.outcome is Outcome.ACKNOWLEDGED and script.stats.late_replies == 1


def test_at_most_two_probes_follow_a_silent_command():
    script = MachineScript(probe_after_s=0.1)
    script.send("P2203", timeout_s=5.0)
    script.elapse(1.0)
    assert script.lines() == ["#1 P2203"] + [f"#{k} M2200" for k in range(2, 2 + MAX_PROBES)]


def test_on_3x_an_unknown_line_that_is_a_fragment_fails_no_command_in_flight():
    # After a reset the fresh board can get the tail of a line cut short and echo it as unknown:
    # it names the G0 code, but it is no command in flight (it had failed the next G0 sent).
    script = MachineScript()
    move = script.send("G0", 30.0, X=205.77, Y=20.05, Z=91.07, F=3000)
    script.arm_says('echo:Unknown command: "G0 X191.75?12 Y2.6491"', "$1 ok ")
    assert move.outcome is Outcome.ACKNOWLEDGED and script.stats.bad_lines == 1


def test_on_3x_a_line_echoed_inside_another_was_merged_and_goes_again_and_one_echoed_alone_is_unknown():
    script = MachineScript()
    move = script.send("G0", 30.0, X=200, Y=0, Z=100, F=3000)
    script.arm_says('echo:Unknown command: "G0 X19#1 G0 X200 Y0 Z100 F3000"')  # a lost line end before it
    script.elapse(RESEND_BACKOFF_S)
    assert script.lines() == ["#1 G0 X200 Y0 Z100 F3000", "#2 G0 X200 Y0 Z100 F3000"]  # it did not run
    script.arm_says("$2 ok ")
    assert move.outcome is Outcome.ACKNOWLEDGED
    unknown = script.send("M9999")
    script.arm_says('echo:Unknown command: "M9999"')
    assert unknown.outcome is Outcome.FAILED and "does not know M9999" in unknown.reason


def test_the_machine_refuses_settings_that_cannot_work():
    with pytest.raises(ValueError, match="max_in_flight"):
        LinkMachine(max_in_flight=0)
    with pytest.raises(ValueError, match="max_attempts"):
        LinkMachine(max_attempts=0)

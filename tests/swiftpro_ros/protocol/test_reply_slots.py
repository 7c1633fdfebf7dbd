"""The host's count of 4.x's reply slots against the firmware's slots as the simulator keeps them
(``sim.firmware_v4.ReplyRing``, itself checked byte for byte against 4.10.0: ``sim/test_differential.py``):
what the counts say, the fillers that close a stream, and the way back in step from any state."""
from __future__ import annotations

import random

import pytest

from swiftpro_ros.protocol.reply_slots import OutOfStep, ReplySlots, bring_in_step
from swiftpro_ros.sim.firmware_v4 import ReplyRing


class Board:
    """The firmware's slots and the host's counts side by side: lines run while the arm moves
    (``busy``) or at rest, where each line's pass prints what it can; the host sees every line printed."""

    def __init__(self) -> None:
        self.ring, self.host, self.printed = ReplyRing(), ReplySlots(), []
        self.held = False

    def line(self, reply: str = "ok", busy: bool = False) -> list[str]:
        self.host.take()
        self.ring.store(reply)
        return [] if busy or self.held else self.idle()

    def idle(self) -> list[str]:
        lines = self.ring.print_idle()
        for text in lines:
            self.host.print_line(text.startswith(" "))
        self.printed += lines
        return lines

    def stream(self, moves: int) -> None:
        for _ in range(moves):
            self.line(busy=True)

    # reply_slots.SlotBoard: one line per pass of the firmware's loop. Replies to fillers sent
    # without waiting are still on their way (``late``) when the next filler goes: they come after
    # it, as they do from the firmware itself, until the link waits for them to stop coming.
    late = 0

    def hold(self) -> None:
        self.held = True

    def resume(self) -> None:
        self.held = False
        self.idle()
        self.late = 0

    def fillers(self, count: int) -> None:
        self.late += sum(len(self.line()) for _ in range(count))

    def fillers_answered(self, count: int) -> int:
        self.fillers(count)
        answered, self.late = self.late, 0
        return answered

    def filler_answered(self) -> bool:
        answered = bool(self.line()) or self.late > 0
        self.late = 0
        return answered

    def answers_at_once(self, n: int = 1) -> bool:
        """The next ``n`` tracked lines are each printed in their own pass."""
        return all(self.line(f"$9{k} ok") == [f"$9{k} ok"] for k in range(n))


def test_a_line_continuing_a_slot_does_not_count_as_a_slot_printed():
    host = ReplySlots()
    host.print_line(False)
    host.print_line(True)
    assert host.printed == 1


@pytest.mark.parametrize("moves", [1, 19, 20, 21, 25, 40, 59, 97])
def test_without_fillers_a_stream_of_more_than_20_lines_leaves_the_next_reply_waiting_and_the_counts_say_so(moves):
    board = Board()
    board.stream(moves)
    board.line("$1 ok", busy=True)
    board.idle()
    lapped_off = (moves + 1) > 20 and (moves + 1) % 20 != 0
    assert board.host.in_step() is not lapped_off
    assert board.answers_at_once() is not lapped_off


@pytest.mark.parametrize("pending", [0, 3, 19])
@pytest.mark.parametrize("moves", [1, 5, 19, 20, 21, 38, 39, 40, 77])
def test_a_stream_closed_with_the_fillers_it_asks_for_leaves_the_slots_in_step(pending, moves):
    board = Board()
    for _ in range(pending):  # replies still held from before the stream: the arm was moving
        board.line(busy=True)
    board.stream(moves)
    fillers = board.host.fillers_to_close(lines_after=1)
    assert fillers + 1 >= board.host.size  # at least a lap: it prints any slot an earlier lap left
    board.stream(fillers)
    board.line("$1 ok", busy=True)
    assert "$1 ok" in board.idle()
    assert board.host.in_step()
    assert board.answers_at_once(45)


def test_the_slots_come_back_in_step_from_any_state_streams_with_moments_of_rest_leave():
    rng = random.Random(7)
    for case in range(300):
        board = Board()
        random_state(board, rng, case)
        bring_in_step(board, board.host)
        assert board.host.in_step()
        assert board.answers_at_once(45), case


def random_state(board: Board, rng: random.Random, case: int) -> None:
    for _ in range(rng.randint(1, 6)):  # streams of any length, each ending at a moment of rest
        board.stream(rng.randint(0, 70))
        if rng.random() < 0.5:
            board.line(f"${case} ok", busy=True)
        board.idle()
        for _ in range(rng.randint(0, 5)):  # lines at rest, printed or not
            board.line()


def test_the_slots_come_back_in_step_when_the_hosts_counts_are_wrong():
    # Seen on 4.10.0 itself after a quick stop mid-stream: a slot whose line ran across the stop is
    # printed empty, and a realtime byte's `ok` that never came makes the host take a reply for it.
    rng = random.Random(11)
    for case in range(300):
        board = Board()
        random_state(board, rng, case)
        board.host.printed += rng.randint(1, board.host.size - 1)
        bring_in_step(board, board.host)
        assert board.host.in_step()
        assert board.answers_at_once(45), case


class CountingHolds(Board):
    holds = 0

    def hold(self) -> None:
        self.holds += 1
        super().hold()


@pytest.mark.parametrize("moves", range(20, 40))  # printing left 0 to 19 slots ahead of where lines go
def test_one_round_brings_the_slots_in_step_whatever_the_counts_say(moves):
    # Seen on 4.10.0 itself: counts one off after a stop sent a whole lap of fillers from where lines
    # went; the last was printed and printing ran on into the slots passed over: out of step again.
    for error in range(20):
        board = CountingHolds()
        board.stream(moves)
        board.idle()
        board.host.printed += error
        bring_in_step(board, board.host)
        assert board.answers_at_once(45), error
        assert board.holds <= 2, error


def test_slots_that_cannot_be_brought_in_step_end_with_a_resume_so_the_arm_is_not_left_held():
    class Moving(Board):  # the arm still moves: nothing is ever printed
        resumes = 0

        def resume(self) -> None:
            self.resumes += 1
            self.held = False

        def fillers_answered(self, count: int) -> int:
            self.stream(count)
            return 0

        def filler_answered(self) -> bool:
            self.line(busy=True)
            return False

    board = Moving()
    with pytest.raises(OutOfStep, match="still moving"):
        bring_in_step(board, board.host)
    assert board.resumes == 3 and not board.held  # the two laps', and the one after the failure

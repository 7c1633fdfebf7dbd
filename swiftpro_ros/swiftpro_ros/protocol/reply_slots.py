"""The host's count of 4.x's reply slots (uarm_protocol.c ``syn_queue``, 20 of them).

Every G/M line takes the next slot as it arrives and its reply waits there until the arm is idle;
then one pass prints the slots in turn from where printing last stopped, up to the first not done
and at most all 20. Nothing keeps a line from taking a slot whose reply is still unprinted, so
when more than 20 lines run between two idle moments the pass prints 20 slots and stops where it
began, while new lines go on elsewhere: every later reply then waits for lines that may never
come (seen on the firmware itself: ``sim/test_differential.py``). Only the board's reset empties
the slots; the 0x18 stop does not.

The host sees both ends: the lines it wrote (``take``) and the replies printed (``print_line``; a
line beginning with a space continues the slot before it, whose text a line without an id kept
and added to). From the two counts it keeps the slots in step: a stream of moves ends with
fillers (``fillers_to_close``) so that the lines run between two idle moments come to a whole
number of laps. The filler is ``M2213 V0``: answered ``ok`` and nothing else on 4.x.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

FILLER_CODE = "M2213"  # uarm_protocol.c: case 2213 returns UARM_CMD_OK and does nothing
FILLER_PARAMS: dict[str, int] = {"V": 0}


@dataclass
class ReplySlots:
    """The two counts, each taken modulo the number of slots where it matters."""

    size: int = 20
    taken: int = 0  # G/M lines the firmware took (written, less those it refused: E23)
    printed: int = 0  # slots printed (reply lines that do not continue the one before)

    def take(self) -> None:
        self.taken += 1

    def refused(self) -> None:
        """``E23 buffer full``: the newest G/M line took no slot."""
        self.taken -= 1

    def print_line(self, continued: bool) -> None:
        if not continued:
            self.printed += 1

    def in_step(self) -> bool:
        """Whether printing stands where the next line goes: true, once every reply has come, of
        slots in step; false means every G/M reply from now on will wait."""
        return (self.printed - self.taken) % self.size == 0

    def fillers_to_close(self, lines_after: int) -> int:
        """Fillers to send before the last ``lines_after`` G/M lines of a busy period, so that the
        pass at its end prints every slot and stops where the next line goes: the period's lines
        then come to whole laps from where printing stands, and at least one lap, which also
        prints any slot an earlier lap left behind."""
        fillers = (self.printed - self.taken - lines_after) % self.size
        return fillers + self.size if fillers + lines_after < self.size else fillers

    def stepped(self) -> None:
        """The slots were found in step (a filler answered at once at rest)."""
        self.printed = self.taken

    def reset(self) -> None:
        """The board restarted: its RAM, the slots with it, is new."""
        self.taken = self.printed = 0


class SlotBoard(Protocol):
    """What bringing the slots back in step needs of the board (``SerialLink`` over the port)."""

    def hold(self) -> None:
        """A feed hold (``!``): nothing prints until the resume; lines still run."""

    def resume(self) -> None:
        """The resume (``~``), and the pass of printed slots after it, until it has ended."""

    def fillers(self, count: int) -> None:
        """``count`` fillers, without waiting for their replies."""

    def fillers_answered(self, count: int) -> int:
        """``count`` fillers, then until their replies have stopped coming; how many came."""

    def filler_answered(self) -> bool:
        """One filler (every reply before it has come); whether its reply comes within a moment."""


class OutOfStep(Exception):
    """The slots could not be brought back in step (the message says why)."""


def bring_in_step(board: SlotBoard, slots: ReplySlots) -> int:
    """With the arm at rest: leave the slots printing where the next line goes and holding no old
    reply, however they stand; how many lines vanished into old slots before one was printed (0:
    they were in step). ``OutOfStep`` if no filler is answered at all (the arm still moving), or
    after three rounds."""
    try:
        return _bring_in_step(board, slots)
    except OutOfStep:
        board.resume()  # a resume lost on the way would leave the arm held: never leave it so
        raise


def _bring_in_step(board: SlotBoard, slots: ReplySlots) -> int:
    """Rounds of: a lap under a feed hold, which leaves no old reply and where printing stands
    against where lines go as it was; one filler, printed at once when they are in step; else
    ``size - 2`` more, so that 19 in all went into the slots from where lines went: where printing
    stood is among them (it was 1 to 19 slots ahead), every filler from it on was printed, and
    printing now stands where the next line goes; another lap prints the replies of those passed
    over. Nothing here trusts the counts (a stop can leave a slot printed empty, a reply can be
    taken for a realtime byte's): what decides is what was answered. Never a whole lap of fillers
    between two laps: the pass would run on into the slots passed over, and out of step again."""
    for _ in range(3):
        _lap_under_hold(board, slots.size)
        if board.filler_answered():
            slots.stepped()
            return 0
        answered = board.fillers_answered(slots.size - 2)
        _lap_under_hold(board, slots.size)
        if board.filler_answered():
            slots.stepped()
            return slots.size - 1 - answered
        if not answered:
            raise OutOfStep(f"4.x answered none of {slots.size} G/M lines at rest: its replies are held "
                            "(is the arm still moving?)")
    raise OutOfStep("4.x's reply slots stayed out of step after three rounds of fillers under a feed hold")


def _lap_under_hold(board: SlotBoard, size: int) -> None:
    board.hold()
    board.fillers(size)
    board.resume()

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

    def out_of_step_by(self) -> int:
        """Lines that would vanish into old slots before one is printed again (0: in step)."""
        return (self.printed - self.taken) % self.size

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

"""What differs between the firmware generations, as the host must speak to each.

3.2.0 (Marlin based) answers every command in order, from one command loop; 4.x (Grbl based)
answers ``P``/``S`` queries at once and holds every ``G``/``M`` reply until the arm is idle, so
replies are in order only within each of those two classes. (Read from the firmware's source:
``Marlin_main.cpp`` for 3.2.0; ``uarm_protocol.c:receive_cmd_line``/``report_parse_result`` for
V4.10.0; see ``docs/firmware.md``.)
"""
from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

from swiftpro_ros.kinematics import firmware, firmware_v4


@dataclass(frozen=True)
class Dialect:
    name: str
    split_classes: bool  # True: P/S and G/M replies are each in order, not with each other
    probe_code: str | None  # a query answered at once that shows what came before it (None: none)
    unsupported: frozenset[str]  # commands this firmware does not have (the host must not send them)
    degrees_per_feed_unit: float  # what one unit of F is, in joint degrees per minute
    # What says the motion has ended: a command answered only then (3.x G2203), or None: the arm
    # found at rest (4.x: a G0's ok leaves whenever the stepper idles, also for a moment mid-motion
    # when the main loop starves its segment buffer: seen on the emulated 4.10.0 with @3 reports on).
    end_of_motion_query: str | None
    boot_banner: str  # the line that says the board has (re)started
    # The firmware's own FK/IK (``kinematics.firmware`` or ``firmware_v4``): what its reports mean
    # and where its targets go.
    kinematics: ModuleType
    rx_bytes: int  # the board's serial receive buffer: what may wait unread while a command runs
    reads_ahead: int = 0  # lines the board takes off the serial buffer into its own queue while moves run
    # The oldest line in flight has left the receive buffer (False: it may still wait there, so
    # every line in flight counts against the buffer).
    oldest_taken: bool = True
    # A G0 is a straight line of the tool, refused through the minimum radius, and holds the command
    # loop until its last segment is queued (3.x); else one joint-space move (4.x).
    straight_moves: bool = False
    # The fastest @3 position reports that leave the motion alone (each is read in the main loop).
    max_report_hz: float = float("inf")
    # A move's reply is held until the stepper idles (4.x uarm_protocol.c: report_parse_result when
    # sys.state is IDLE): once the arm has stood at the move's end a while, a reply not come is lost.
    move_replies_at_idle: bool = False
    # G/M replies wait in this many slots until the arm is idle (``reply_slots.py``; 0: none do).
    reply_slots: int = 0
    # A byte the firmware stops on at once, wherever it is in the input (4.x: 0x18, a reset that
    # re-reads the encoders); None: the stop is a command (3.x M2000, urgent, ahead of the queue).
    realtime_stop: bytes | None = None

    def order_class(self, code: str) -> str:
        """Replies are in order within a class."""
        if self.split_classes and code[:1] in ("P", "S"):
            return "async"
        return "sync"

    def probe_for(self, code: str) -> str | None:
        """The probe that can show a lost reply of ``code`` (one in the same order class)."""
        if self.probe_code is None or self.order_class(self.probe_code) != self.order_class(code):
            return None
        return self.probe_code


MARLIN_3 = Dialect("3.x", split_classes=False, probe_code="M2200", unsupported=frozenset(),
                   degrees_per_feed_unit=1.0, end_of_motion_query="G2203", boot_banner="start",
                   kinematics=firmware,
                   rx_bytes=64,  # the Arduino core's ring; nothing reads it while a move waits
                   # Each @3 report holds 3.2.0's loop ~30 ms (three sensors read over bit-banged I2C)
                   # and a G0's first segments ~18 ms, before the loop takes even the oldest line:
                   # two 40-byte lines then overflowed the ring (measured on the emulated board).
                   oldest_taken=False,
                   straight_moves=True)
# 4.x: F is in planner units per minute, one unit being 80 joint degrees (settings: 6400 steps per
# unit, 80 steps per degree); M2000, M2200 and G2203 answer E20; buttons are not reported.
GRBL_4 = Dialect("4.x", split_classes=True, probe_code="P2203",
                 unsupported=frozenset({"M2000", "M2200", "G2203", "M2213"}),
                 degrees_per_feed_unit=80.0, end_of_motion_query=None, boot_banner="@1",
                 kinematics=firmware_v4, realtime_stop=b"\x18",
                 rx_bytes=128,  # serial.h RX_BUFFER_SIZE
                 # Lines go at once into the 20 slots of uarm_protocol.c's queue and each move into the
                 # planner; past its 17 free blocks mc_line waits and nothing more is read.
                 reads_ahead=16,
                 # Each @3 reads the three angle sensors in the main loop, which then feeds Grbl's
                 # segment buffer too late: moves at 3000 mm/min took 2.5x their time at 20 Hz,
                 # 1.4x at 5 Hz, 1.15x at 2 Hz (measured on the emulated 4.10.0).
                 max_report_hz=5.0, move_replies_at_idle=True, reply_slots=20)


def dialect_for(version: str) -> Dialect:
    """The dialect of a firmware version as ``P2203`` gives it (``3.2.0``, ``V4.10.0``, ``4.10.0``)."""
    major = version.lstrip("vV").split(".", 1)[0]
    if major == "4":
        return GRBL_4
    if major in ("3", "2", "1", "0"):
        return MARLIN_3
    raise ValueError(f"unknown firmware generation {version!r} (3.x and 4.x are supported)")

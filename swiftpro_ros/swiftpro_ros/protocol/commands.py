"""What each command must be answered with, and whether it is safe to send again.

The table is the link's knowledge of the firmware's commands (3.2.0 and 4.x): the payload a reply
must carry (a reply without it is malformed, never half-used), and when a command whose reply was
lost or garbled may be sent again without changing what the arm ends up doing:

* ``ALWAYS``: read-only queries; asking again changes nothing.
* ``IF_LAST_OF_KIND``: absolute moves and settings; doing one twice ends in the same state, but only
  while no later command of the same kind was sent (a resend after it would undo that later one:
  two absolute moves reordered end at the wrong target).
* ``NEVER``: relative moves, dwell-free one-shots with side effects (quick stop, EEPROM writes,
  encoder calibration, buzzer); a lost reply fails them with the reason.
"""
from __future__ import annotations

import enum
import re
from dataclasses import dataclass

from swiftpro_ros.protocol.messages import Reply, is_number


class Resend(enum.Enum):
    ALWAYS = "always"
    IF_LAST_OF_KIND = "if no later command of its kind was sent"
    NEVER = "never"


class Payload(enum.Enum):
    NONE = "nothing"  # a plain `ok`
    NUMBERS = "letter-number fields"  # e.g. B90.00 L90.00 R40.00
    TEXT = "one V<text> field"  # e.g. V3.2.0; 4.x's P2201 gives the text alone (SwiftPro)


@dataclass(frozen=True)
class CommandSpec:
    code: str
    resend: Resend
    kind: str  # commands of one kind undo each other: motion, pump, ...
    payload: Payload = Payload.NONE
    fields: str = ""  # letters a NUMBERS reply must carry
    meaning: str = ""
    undoes: tuple[str, ...] = ()  # other kinds whose earlier commands it makes unsafe to resend


_TEXT_VALUE = re.compile(r"^[A-Za-z0-9._\-]+$")
_Q = Resend.ALWAYS
_ABS = Resend.IF_LAST_OF_KIND
_NO = Resend.NEVER

_SPECS = [
    # motion (an `ok E22 unreachable` / `ok E26 unreachable` is a complete reply too)
    CommandSpec("G0", _ABS, "motion", meaning="move to X Y Z (mm) at F"),
    CommandSpec("G1", _ABS, "motion", meaning="move to X Y Z (mm) at F"),
    CommandSpec("G2201", _ABS, "motion", meaning="move to polar S R H"),
    CommandSpec("G2202", _ABS, "motion", meaning="one joint to V degrees (N3: the wrist servo)"),
    CommandSpec("G2204", _NO, "motion", meaning="relative move X Y Z"),
    CommandSpec("G2205", _NO, "motion", meaning="relative polar move"),
    CommandSpec("G2203", _Q, "sync", meaning="answered when the motion has ended"),
    CommandSpec("G2004", _NO, "dwell", meaning="dwell P ms"),
    CommandSpec("M2000", _NO, "stop", meaning="quick stop", undoes=("motion",)),
    # settings
    CommandSpec("M17", _ABS, "attach", meaning="attach every motor"),
    CommandSpec("M2019", _ABS, "attach", meaning="detach every motor", undoes=("motion",)),
    CommandSpec("M2201", _ABS, "attach", meaning="attach one motor"),
    CommandSpec("M2202", _ABS, "attach", meaning="detach one motor", undoes=("motion",)),
    CommandSpec("M2120", _ABS, "report-interval", meaning="@3 report interval, s"),
    CommandSpec("M2122", _ABS, "motion-report", meaning="@9 reports on/off"),
    CommandSpec("M2213", _ABS, "buttons", meaning="base buttons: firmware default or reported"),
    CommandSpec("M2231", _ABS, "pump", meaning="pump on/off"),
    CommandSpec("M2232", _ABS, "gripper", meaning="gripper close/open"),
    CommandSpec("M2400", _ABS, "mode", meaning="end-effector mode", undoes=("motion",)),
    CommandSpec("M2410", _ABS, "height-offset", meaning="end-effector height offset", undoes=("motion",)),
    CommandSpec("M2411", _ABS, "front-offset", meaning="end-effector front offset", undoes=("motion",)),
    CommandSpec("M2210", _NO, "buzzer", meaning="buzzer"),
    CommandSpec("M2211", _Q, "eeprom-read", Payload.NUMBERS, "V", "EEPROM read"),
    CommandSpec("M2212", _NO, "eeprom", meaning="EEPROM write"),
    CommandSpec("M2401", _NO, "encoder-reference", meaning="store the encoders' reference"),
    # queries
    CommandSpec("M2200", _Q, "query", Payload.NUMBERS, "V", "is moving"),
    CommandSpec("M2203", _Q, "query", Payload.NUMBERS, "V", "is a motor attached"),
    CommandSpec("M2220", _Q, "query", Payload.NUMBERS, "BLR", "angles of a point"),
    CommandSpec("M2221", _Q, "query", Payload.NUMBERS, "XYZ", "point of angles"),
    CommandSpec("M2222", _Q, "query", Payload.NUMBERS, "V", "is a point reachable"),
    CommandSpec("P2200", _Q, "query", Payload.NUMBERS, "BLR", "drive angles, deg"),
    CommandSpec("P2201", _Q, "query", Payload.TEXT, meaning="device name"),
    CommandSpec("P2202", _Q, "query", Payload.TEXT, meaning="hardware version"),
    CommandSpec("P2203", _Q, "query", Payload.TEXT, meaning="firmware version"),
    CommandSpec("P2204", _Q, "query", Payload.TEXT, meaning="API version"),
    CommandSpec("P2205", _Q, "query", Payload.TEXT, meaning="MAC / unique id"),
    CommandSpec("P2206", _Q, "query", Payload.NUMBERS, "V", "one joint's angle"),
    CommandSpec("P2220", _Q, "query", Payload.NUMBERS, "XYZ", "position, mm"),
    CommandSpec("P2221", _Q, "query", Payload.NUMBERS, "SRH", "polar position"),
    CommandSpec("P2231", _Q, "query", Payload.NUMBERS, "V", "pump state"),
    CommandSpec("P2232", _Q, "query", Payload.NUMBERS, "V", "gripper state"),
    CommandSpec("P2233", _Q, "query", Payload.NUMBERS, "V", "tip switch"),
    CommandSpec("P2234", _Q, "query", Payload.NUMBERS, "V", "power"),
    CommandSpec("P2242", _Q, "query", Payload.NUMBERS, "BLR", "raw encoder values"),
    CommandSpec("P2400", _Q, "query", Payload.NUMBERS, "V", "mode"),
]
COMMANDS: dict[str, CommandSpec] = {spec.code: spec for spec in _SPECS}


def spec_of(code: str) -> CommandSpec:
    """The command's spec; a code not in the table is never resent and its reply is taken as it is."""
    return COMMANDS.get(code) or CommandSpec(code, Resend.NEVER, code, meaning="not in the table")


def reply_problem(code: str, reply: Reply) -> str | None:
    """Why ``reply`` cannot be the firmware's answer to ``code`` (None: it can)."""
    spec = COMMANDS.get(code)
    if spec is None:
        return None
    payload = reply.payload
    if reply.error is not None:
        # Errors carry no payload, except the moves' forced `ok E22 unreachable`.
        if payload and not (reply.ok and payload == ("unreachable",)):
            return f"an error reply with stray text {' '.join(payload)!r}"
        return None
    if not reply.ok:
        return "neither ok nor an error code"
    if spec.payload is Payload.NONE:
        return f"stray text {' '.join(payload)!r} after ok" if payload else None
    if spec.payload is Payload.TEXT:
        if len(payload) != 1 or not _TEXT_VALUE.match(payload[0]):
            return f"expected one V<text> field, got {' '.join(payload)!r}"
        return None
    letters = []
    for token in payload:
        if len(token) < 2 or not token[0].isalpha() or not is_number(token[1:]):
            return f"field {token!r} is not a letter and a number"
        letters.append(token[0].upper())
    missing = [letter for letter in spec.fields if letter not in letters]
    if missing:
        return f"the fields {', '.join(missing)} are missing"
    if len(letters) != len(set(letters)):
        return "a field appears twice"
    return None

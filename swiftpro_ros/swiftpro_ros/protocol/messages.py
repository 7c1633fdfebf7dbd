"""Parsing and formatting the lines of the Swift Pro's serial protocol.

Host to arm: ``#<id> <CODE> <L><value> ...`` (the id is optional). Arm to host: replies
``$<id> ok [payload]`` or ``$<id> E<code> [payload]`` (``ok`` alone without an id), reports
``@<n> ...``, and Marlin's ``echo:Unknown command: "..."``.
"""
from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass, field

ERROR_MESSAGES: dict[int, str] = {
    20: "command does not exist",
    21: "parameter wrong",
    22: "out of range / unreachable",
    23: "buffer full",
    24: "no power",
    25: "operation failed",
    26: "path unavailable (crosses the minimum radius)",
}
MAX_ID = 9999
_CODE = re.compile(r"^[GMP]\d+$")
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class ProtocolError(ValueError):
    """A line that is not valid protocol."""


def _is_digits(text: str) -> bool:
    """ASCII digits only: str.isdigit() also takes '²' and other digits int() refuses."""
    return text.isascii() and text.isdigit()


def is_number(text: str) -> bool:
    """A finite decimal number as the protocol writes them (no nan, no inf, no 1e999)."""
    return bool(_NUMBER.match(text)) and math.isfinite(float(text))


def error_in_words(code: int) -> str:
    return f"E{code} {ERROR_MESSAGES.get(code, 'unknown error')}"


@dataclass(frozen=True)
class Command:
    """One host-to-arm command line."""

    code: str  # e.g. "G0", "M2120", "P2200"
    params: dict[str, str] = field(default_factory=dict)  # letter -> raw value text
    id: int | None = None

    def number(self, letter: str, default: float | None = None) -> float:
        """A parameter as a float; ``ProtocolError`` when missing (without default) or not a number."""
        raw = self.params.get(letter)
        if raw is None:
            if default is None:
                raise ProtocolError(f"{self.code} needs parameter {letter}")
            return default
        if not is_number(raw):
            raise ProtocolError(f"{self.code} parameter {letter}{raw} is not a number")
        return float(raw)

    def line(self) -> str:
        body = " ".join([self.code, *(f"{k}{v}" for k, v in self.params.items())])
        return f"#{self.id} {body}" if self.id is not None else body


def format_number(value: float) -> str:
    """Numbers as the host sends them: up to 4 decimals, no exponent, no trailing zeros."""
    text = f"{value:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def make_command(code: str, id: int | None = None, **params: float | int | str) -> Command:
    return Command(code, {k: v if isinstance(v, str) else format_number(float(v)) for k, v in params.items()}, id)


def parse_command(line: str) -> Command:
    """Parse ``[#id] CODE [Lvalue ...]``; ``ProtocolError`` says what is wrong."""
    tokens = line.strip().split()
    if not tokens:
        raise ProtocolError("empty line")
    command_id = None
    if tokens[0].startswith("#"):
        if not _is_digits(tokens[0][1:]):
            raise ProtocolError(f"bad command id {tokens[0]!r}")
        command_id = int(tokens[0][1:])
        tokens = tokens[1:]
        if not tokens:
            raise ProtocolError("command id without a command")
    code = tokens[0].upper()
    if not _CODE.match(code):
        raise ProtocolError(f"unknown command {tokens[0]!r}")
    params: dict[str, str] = {}
    for token in tokens[1:]:
        letter, value = token[0].upper(), token[1:]
        if not letter.isalpha():
            raise ProtocolError(f"bad parameter {token!r}")
        params[letter] = value
    return Command(code, params, command_id)


@dataclass(frozen=True)
class Reply:
    """The arm's answer to one command."""

    id: int | None
    ok: bool
    error: int | None = None  # E<code>, also when forced to ok ("ok E22 unreachable")
    payload: tuple[str, ...] = ()

    @property
    def accepted(self) -> bool:
        return self.ok and self.error is None

    def values(self) -> dict[str, float]:
        """Payload tokens like ``X150.00`` as {"X": 150.0}; non-numeric tokens are skipped."""
        out = {}
        for token in self.payload:
            if len(token) > 1 and token[0].isalpha() and is_number(token[1:]):
                out[token[0].upper()] = float(token[1:])
        return out

    def text_value(self) -> str:
        """The first payload token without its letter (``V3.2.0`` -> ``3.2.0``)."""
        if not self.payload:
            raise ProtocolError("reply has no payload")
        token = self.payload[0]
        return token[1:] if token[:1] in ("V", "v") else token

    def line(self) -> str:
        head = [f"${self.id}"] if self.id is not None else []
        status = (["ok"] if self.ok else []) + ([f"E{self.error}"] if self.error is not None else [])
        return " ".join(head + status + list(self.payload))


class ReportKind(enum.IntEnum):
    """What an ``@n`` line reports (both generations; ``docs/firmware.md``)."""

    STARTED = 1  # 4.x's start-up line, bare `@1`
    POSITION = 3  # `@3 X Y Z R`: the firmware's FK of its angle sensors, at the M2120 interval
    BUTTON = 4  # `@4 B<button> V<event>` (3.x)
    POWER = 5  # `@5 V<0|1>`: the 12 V supply went off or on
    TIP_SWITCH = 6  # `@6 N0 V<0|1>`
    TEMPERATURE = 7  # `@7`: a temperature error
    MOTION = 9  # `@9 V0`: motion stopped (4.x: a feed hold's answer too)


@dataclass(frozen=True)
class Report:
    """An unsolicited ``@n`` line (``kind``: a ``ReportKind`` where the number is known)."""

    kind: int
    payload: tuple[str, ...]

    def values(self) -> dict[str, float]:
        return Reply(None, True, None, self.payload).values()

    def line(self) -> str:
        return " ".join([f"@{int(self.kind)}", *self.payload])


@dataclass(frozen=True)
class Echo:
    """Any other line (Marlin's ``echo:``, start-up banners)."""

    text: str


def parse_reply_line(line: str) -> Reply | Report | Echo:
    """Classify one arm-to-host line; ``ProtocolError`` for a malformed ``$``/``@`` line."""
    text = line.strip()
    tokens = text.split()
    if not tokens:
        return Echo("")
    head = tokens[0]
    if head.startswith("$"):
        if not _is_digits(head[1:]) or len(tokens) < 2:
            raise ProtocolError(f"malformed reply {text!r}")
        return _reply(int(head[1:]), tokens[1:], text)
    if head.lower() == "ok":
        return _reply(None, tokens, text)
    if head.startswith("@"):
        if not _is_digits(head[1:]):
            raise ProtocolError(f"malformed report {text!r}")
        return Report(_report_kind(int(head[1:])), tuple(tokens[1:]))
    return Echo(text)


def _report_kind(number: int) -> int:
    try:
        return ReportKind(number)
    except ValueError:  # a kind this project does not know: kept as its number
        return number


def _reply(command_id: int | None, tokens: list[str], text: str) -> Reply:
    ok = tokens[0].lower() == "ok"
    rest = tokens[1:] if ok else tokens
    error = None
    if rest and re.fullmatch(r"E\d+", rest[0]):
        error = int(rest[0][1:])
        rest = rest[1:]
    elif not ok:
        raise ProtocolError(f"malformed reply {text!r}")
    return Reply(command_id, ok, error, tuple(rest))

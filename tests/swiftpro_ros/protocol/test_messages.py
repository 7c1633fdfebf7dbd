import pytest

from swiftpro_ros.protocol.messages import (
    Command,
    Echo,
    ProtocolError,
    Reply,
    Report,
    ReportKind,
    error_in_words,
    make_command,
    parse_command,
    parse_reply_line,
)


def test_parse_command_with_id_and_parameters():
    command = parse_command("#12 G0 X200.5 Y-10 Z100 F6000")
    assert command == Command("G0", {"X": "200.5", "Y": "-10", "Z": "100", "F": "6000"}, 12)
    assert command.number("Y") == -10.0
    assert command.number("E", 3.0) == 3.0


def test_parse_command_without_id_as_the_makers_ros1_node_sends_it():
    assert parse_command("G2202 N3 V90\r\n") == Command("G2202", {"N": "3", "V": "90"}, None)


@pytest.mark.parametrize("line, message", [
    ("", "empty line"),
    ("#x G0", "bad command id"),
    ("#5", "command id without a command"),
    ("HELLO", "unknown command"),
    ("G0 5", "bad parameter"),
])
def test_parse_command_rejects_malformed_lines(line, message):
    with pytest.raises(ProtocolError, match=message):
        parse_command(line)


def test_missing_or_non_numeric_parameter_is_a_protocol_error():
    with pytest.raises(ProtocolError, match="needs parameter V"):
        parse_command("M2120").number("V")
    with pytest.raises(ProtocolError, match="not a number"):
        parse_command("M2120 Vabc").number("V")


def test_make_command_formats_numbers_compactly():
    assert make_command("G0", 7, X=200.0, Y=-0.00001, Z=12.34567, F=6000).line() == "#7 G0 X200 Y0 Z12.3457 F6000"


def test_parse_replies_reports_and_echo():
    assert parse_reply_line("$3 ok B90.00 L45.50 R10.25\r\n") == Reply(3, True, None, ("B90.00", "L45.50", "R10.25"))
    assert parse_reply_line("$3 ok B90.00 L45.50 R10.25").values() == {"B": 90.0, "L": 45.5, "R": 10.25}
    failed_move = parse_reply_line("$8 ok E22 unreachable")
    assert failed_move.ok and failed_move.error == 22 and not failed_move.accepted
    assert parse_reply_line("$9 E21") == Reply(9, False, 21, ())
    assert parse_reply_line("ok") == Reply(None, True)
    assert parse_reply_line("@3 X1.00 Y2.00 Z3.00 R90.00") == Report(3, ("X1.00", "Y2.00", "Z3.00", "R90.00"))
    assert parse_reply_line('echo:Unknown command: "G9"') == Echo('echo:Unknown command: "G9"')
    assert parse_reply_line("$1 ok V3.2.0").text_value() == "3.2.0"


def test_a_report_s_kind_is_named_and_an_unknown_kind_keeps_its_number():
    position = parse_reply_line("@3 X1.00 Y2.00 Z3.00 R90.00")
    assert position.kind is ReportKind.POSITION and position.line() == "@3 X1.00 Y2.00 Z3.00 R90.00"
    assert parse_reply_line("@9 V0").kind is ReportKind.MOTION
    assert parse_reply_line("@1").kind is ReportKind.STARTED
    unknown = parse_reply_line("@8 V1")
    assert unknown.kind == 8 and not isinstance(unknown.kind, ReportKind) and unknown.line() == "@8 V1"


@pytest.mark.parametrize("line", ["$x ok", "$4", "$4 maybe", "@x V1"])
def test_parse_reply_line_rejects_garbled_replies(line):
    with pytest.raises(ProtocolError):
        parse_reply_line(line)


def test_reply_line_round_trips():
    for text in ["$3 ok B90.00 L45.50 R10.25", "$8 ok E22 unreachable", "$9 E24", "ok V1"]:
        assert parse_reply_line(text).line() == text


def test_errors_are_said_in_words():
    assert error_in_words(24) == "E24 no power"
    assert error_in_words(99) == "E99 unknown error"

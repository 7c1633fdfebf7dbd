"""Fuzzing the line parser, the reply validation and the link machine's line handling: random bytes,
truncated lines, spliced reports, huge numbers and NaN raise nothing but the project's errors."""
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from swiftpro_ros.protocol.commands import COMMANDS, reply_problem
from swiftpro_ros.protocol.machine import Ended, LinkMachine
from swiftpro_ros.protocol.messages import ProtocolError, Reply, make_command, parse_command, parse_reply_line
from swiftpro_ros.protocol.pending import Outcome, PendingCommand

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
GOOD_LINES = ["$1 ok B90.00 L45.10 R30.00", "$2 ok", "$3 ok E22 unreachable", "$4 E21", "@3 X200.00 Y0.00 Z100.00 R90",
              "@9 V0", "@5 V1", "ok", 'echo:Unknown command: "G9999"', "start", "$5 ok VSwiftPro"]
numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(
    ["nan", "inf", "-inf", "1e999", "9" * 400, "-0", ".", "", "1.2.3", "0x10"]))
tokens = st.one_of(st.builds(lambda letter, number: letter + number, st.sampled_from("BLRXYZVSNE"), numbers),
                   st.sampled_from(["ok", "E22", "unreachable", "$", "@", "#", "$1", "@9"]),
                   st.text(max_size=8))


@st.composite
def mangled_lines(draw) -> str:
    """Lines as a bad cable makes them: truncated, spliced, with random tokens and bytes."""
    base = draw(st.sampled_from(GOOD_LINES))
    kind = draw(st.integers(0, 4))
    if kind == 0:
        return base[: draw(st.integers(0, len(base)))]
    if kind == 1:
        at = draw(st.integers(0, len(base)))
        return base[:at] + draw(st.sampled_from(["@9 V0", "@3 X1 Y2 Z3 R4", "@"])) + base[at:]
    if kind == 2:
        return " ".join([base.split()[0], *draw(st.lists(tokens, max_size=6))])
    if kind == 3:
        return draw(st.binary(max_size=60)).decode("ascii", errors="replace")
    return draw(st.text(max_size=80))


@FUZZ
@given(mangled_lines())
@example("$\u00b2 ok")  # '²'.isdigit() is true, int('²') raises
@example("@\u00b2 V0")
def test_the_reply_parser_raises_only_protocol_errors(line):
    try:
        parsed = parse_reply_line(line)
    except ProtocolError:
        return
    if isinstance(parsed, Reply):
        for code in ("P2200", "G0", "P2203", "M2200", "M17"):
            problem = reply_problem(code, parsed)
            assert problem is None or isinstance(problem, str)
            if problem is None and code == "P2200" and parsed.accepted:
                assert set("BLR") <= set(parsed.values())  # what passes can be used


@FUZZ
@given(st.one_of(mangled_lines(), st.text(max_size=60)))
@example("#\u00b2 G0")
def test_the_command_parser_raises_only_protocol_errors(line):
    try:
        command = parse_command(line)
    except ProtocolError:
        return
    for letter in command.params:
        try:
            command.number(letter)
        except ProtocolError:
            pass


@FUZZ
@given(st.lists(mangled_lines(), max_size=8), st.sampled_from(sorted(COMMANDS)))
def test_the_machine_survives_any_sequence_of_lines_with_commands_waiting(lines, code):
    machine = LinkMachine(probe_after_s=60.0)
    machine.port_opened(0.0)
    waiting = [PendingCommand(code, make_command(code, None).line(), 2.0), PendingCommand("P2200", "P2200", 2.0)]
    for command in waiting:
        machine.submit(command, 0.0)
    while (sent := machine.next_line(0.0)) is not None:
        machine.written(sent)
    assert all(c.id for c in waiting)  # both went out
    for k, line in enumerate(lines + [f"${waiting[0].id} ok"]):
        machine.receive(line, 0.01 * (k + 1))
    ended = [event.command for event in machine.drain() if isinstance(event, Ended)]
    for command in waiting:
        assert ended.count(command) <= 1  # each ended at most once
        if command.ended:
            assert command in ended
            assert command.outcome in (Outcome.ACKNOWLEDGED, Outcome.REJECTED, Outcome.FAILED)
            assert command.outcome is not Outcome.ACKNOWLEDGED or command.reply is not None
    s = machine.stats
    assert s.acknowledged + s.rejected + s.failed == sum(c.ended for c in waiting)

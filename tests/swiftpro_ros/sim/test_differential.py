"""The simulator against the maker's firmware itself: the same command stream sent to both, for
each generation, and what came back compared byte for byte (numbers within what the 12-bit angle
sensors leave). Every difference that stays is listed in ``KNOWN`` with why; a listed one that no
longer differs fails too, so the list cannot go stale. Skipped, with one line, where simavr or the
images are missing."""
from __future__ import annotations

import re
import time
from dataclasses import dataclass

import numpy as np
import pytest

from helpers.firmware_wire import KINDS, START_TEXT, Wire, served
from swiftpro_ros.sim import board
from swiftpro_ros.sim.arm import Button, SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort
from swiftpro_ros.sim.port import SimulatedPort

MISSING = board.missing()
pytestmark = pytest.mark.skipif(bool(MISSING), reason=MISSING)

SENSED = 0.3  # mm or degrees: a reading through the emulated 12-bit sensors against the body's truth
COMPUTED = 0.011  # a conversion the firmware computes (M2220, M2221): its last printed digit
NUMBER = re.compile(rb"-?\d+\.\d+")

# (line sent, tolerance for the numbers in its answer). A line without "#" gets no id: its answer is
# whatever comes within a second. Settings-changing lines come last, so the rest see the defaults.
STREAMS: dict[str, list[tuple[str, float]]] = {
    "3.2.0": [
        ("#1 P2203", 0), ("#2 P2201", 0), ("#3 P2202", 0), ("#4 P2204", 0), ("#5 P2205", 0),
        ("#6 P2200", SENSED), ("#7 P2220", SENSED), ("#8 P2221", SENSED), ("#9 P2206 N0", SENSED),
        ("#10 P2206 N4", 0), ("#11 P2206", 0), ("#12 P2231", 0), ("#13 P2232", 0), ("#14 P2233", 0),
        ("#15 P2234", 0), ("#16 P2400", 0), ("#17 P2245", 0), ("#18 M2203 N1", 0), ("#19 M2203 N9", 0),
        ("#20 M2210 F1000 T100", 0), ("#21 M2120 V0", 0), ("#22 M2122 V0", 0), ("#23 M2213 V0", 0),
        ("#24 M2231 V0", 0), ("#25 M2232 V0", 0), ("#26 M2220 X200 Y0 Z100", COMPUTED),
        ("#27 M2221 B90 L90 R40", COMPUTED), ("#28 M2222 X200 Y0 Z100", 0), ("#29 M2222 X500 Y0 Z100", 0),
        ("#30 M9999", 0), ("#31 G9999", 0), ("#32 P2250", 0), ("hello", 0), ("g0 x200 y0 z100", 0),
        ("#33 M2120 v0.5", 0), ("#34 G0 X-10 Y100 Z100", 0), ("#35 G0 X500 Y0 Z100", 0),
        ("#36 G0 X200 Y0 Z100 F3000", 0), ("#37 G2203", SENSED), ("#38 P2220", SENSED),
        ("#39 G2202 N3 V200", 0), ("#40 G2202 N7 V10", 0), ("#41 M2201 N9", 0),
        ("#53 M2200", 0), ("#54 G1 X200 Y0 Z100 F1000", 0), ("#55 M2200", 0), ("#56 G2203", 0),
        ("#57 G2204 X10 Y0 Z0 F1000", 0), ("#58 G2203", 0), ("#59 P2220", SENSED), ("#60 G2205 S10 R0 H0 F1000", 0),
        ("#61 G2203", 0), ("#62 P2220", SENSED), ("#63 G2004 P200", 0), ("#64 M2211 N0 A10 T1", 0),
        ("#65 M2212 N0 A400 T1 V7", 0), ("#66 M2211 N0 A400 T1", 0), ("#67 M2211 N0 A402 T2", 0),
        ("#68 M2211 A10 T1", 0), ("#69 M2245 V1", 0), ("#70 M2245", 0), ("#71 M2401 V12345", 0),
        ("#72 M2401 V22765", 0), ("#73 P2220", SENSED), ("#74 P2200", SENSED), ("#75 M2231 V1", 0),
        ("#76 P2231", 0), ("#77 M2231 V0", 0), ("#78 G2202 N3 V30", 0), ("#79 P2206 N3", 0),
        ("#80 G2202 N3 V90", 0),
        ("#42 M2120 V-1", 0),
        ("#43 M2400 S9", 0), ("#44 P2400", 0), ("#45 M2400 S1", 0), ("#46 P2400", 0), ("#47 M2410 S60", 0),
        ("#48 M2411 S70", 0), ("#49 M2220 X200 Y0 Z100", COMPUTED), ("#50 M2400 S0", 0), ("#51 P2400", 0),
        ("#52 G2201 S500 R90 H100 F1000", 0),
    ],
    "4.10.0": [
        ("#1 P2203", 0), ("#2 P2201", 0), ("#3 P2202", 0), ("#4 P2204", 0), ("#5 P2205", 0),
        ("#6 P2200", SENSED), ("#7 P2220", SENSED), ("#8 P2221", SENSED), ("#9 P2206 N0", SENSED),
        ("#10 P2206 N4", 0), ("#11 P2206", 0), ("#12 P2231", 0), ("#13 P2232", 0), ("#14 P2233", 0),
        ("#15 P2234", 0), ("#16 P2400", 0), ("#17 M2203 N1", 0), ("#18 M2203 N9", 0),
        ("#19 M2210 F1000 T100", 0), ("#20 M2120 V0", 0), ("#21 M2122 V0", 0), ("#22 M2213 V0", 0),
        ("#23 M2231 V0", 0), ("#24 M2232 V0", 0), ("#25 M2220 X200 Y0 Z100", COMPUTED),
        ("#26 M2221 B90 L90 R40", COMPUTED), ("#27 M2222 X200 Y0 Z100", 0), ("#28 M9999", 0), ("#29 G9999", 0),
        ("#30 G2203", 0), ("#31 M2000", 0), ("hello", 0), ("#32 G0 X-10 Y100 Z100", 0),
        ("#33 G0 X200 Y0 Z100 F3000", 0), ("#34 P2220", SENSED), ("#38 M2231 V1", 0), ("#39 P2231", 0),
        ("#40 M2231 V0", 0),
        ("#41 M2200", 0), ("#42 G1 X200 Y0 Z100 F1000", 0), ("#43 G2204 X10 Y0 Z0 F1000", 0), ("#44 P2220", SENSED),
        ("#45 G2205 S10 R0 H0 F1000", 0), ("#46 P2220", SENSED), ("#47 G2004 P200", 0), ("#48 M2211 N0 A10 T1", 0),
        ("#49 M2212 N1 A400 T1 V7", 0), ("#50 M2211 N1 A400 T1", 0), ("#51 M2211 N1 A10 T4", 0),
        ("#52 M2212 N1 A10 T1 V-1", 0), ("#53 M2211 N1 A65530 T1", 0), ("#54 M2245 V1", 0), ("#55 M2123 V1", 0),
        ("#56 M2123 V0", 0), ("#57 M2401", 0), ("#58 P2220", SENSED),
        ("#35 M2120 V-1", 0), ("#36 M2400 S9", 0), ("#37 P2400", 0),
    ],
}

# (firmware, line sent) -> why the simulator answers otherwise, and stays so
KNOWN = {
    ("3.2.0", "#5 P2205"): "the MAC comes from the Bluetooth module, which the emulated board does not have "
                           "(the firmware answers an empty V); the simulator answers a real arm's kind of MAC",
    ("4.10.0", "#3 P2202"): "4.x reads the hardware version from the board (the emulated one says 3.3.0); "
                            "the simulator answers the 3.3.1 that the maker's SDK examples print",
    ("4.10.0", "#5 P2205"): "the MAC comes from the external EEPROM, blank (0xFF) on the emulated board",
    ("3.2.0", "#69 M2245 V1"): "the Bluetooth module takes the name; the emulated board has none (the firmware "
                               "answers E25 Set BT name fail!); the simulator answers a real arm's ok",
    ("4.10.0", "#50 M2211 N1 A400 T1"): "the emulated board has no external EEPROM chip on PB6/PB7: the firmware "
                                        "ignores the NACK and prints what its stack held (V0); the simulator reads "
                                        "back a real arm's chip (V7, as written)",
    ("4.10.0", "#51 M2211 N1 A10 T4"): "the same missing chip (the firmware prints V-0.0000); the simulator's chip "
                                       "is blank there (a float of four 0xFF bytes: nan)",
}


@dataclass
class Exchange:
    line: str
    answer: bytes


def _answer(wire: Wire, line: str) -> bytes:
    """What came for ``line``: up to its reply and the line ends after it, or a second's worth."""
    since = wire.send(line)
    found = re.match(r"#(\d+) ", line)
    if found:
        wire.until(rb"(\$%s [^\n]*|Unknown command: [^\n]*)\n" % found.group(1).encode(), 20.0, since)
    wire.read_for(0.4 if found else 1.0)  # the empty line some replies end with, and nothing else
    return wire.raw[since:]


def _session(kind: str, firmware: str, folder) -> tuple[bytes, list[Exchange]]:
    with served(kind, firmware, folder, SimulatedArm()) as (_, _, wire):
        wire.read_for(0.5)
        boot = wire.raw
        return boot, [Exchange(line, _answer(wire, line)) for line, _ in STREAMS[firmware]]


@pytest.fixture(scope="module", params=list(STREAMS))
def sessions(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"differential-{request.param}")
    return request.param, {kind: _session(kind, request.param, folder) for kind in KINDS}


def _same(a: bytes, b: bytes, tolerance: float) -> bool:
    """Byte for byte, except numbers, which may differ by ``tolerance`` (their digits count alike)."""
    if NUMBER.sub(b"#", a) != NUMBER.sub(b"#", b):
        return False
    x = np.array([float(v) for v in NUMBER.findall(a)])
    y = np.array([float(v) for v in NUMBER.findall(b)])
    digits = [len(v.split(b".")[1]) for v in NUMBER.findall(a)] == [len(v.split(b".")[1]) for v in NUMBER.findall(b)]
    return digits and bool(np.all(np.abs(x - y) <= tolerance))


def test_every_reply_is_the_firmwares_byte_for_byte_or_listed_with_why(sessions):
    firmware, by_kind = sessions
    tolerances = dict(STREAMS[firmware])
    simulated, emulated = by_kind["simulator"][1], by_kind["emulated"][1]
    unlisted, stale = [], []
    for sim, emu in zip(simulated, emulated):
        same = _same(sim.answer, emu.answer, tolerances[sim.line])
        listed = (firmware, sim.line) in KNOWN
        if not same and not listed:
            unlisted.append(f"{sim.line!r}: simulator {sim.answer!r}, firmware {emu.answer!r}")
        if same and listed:
            stale.append(f"{sim.line!r} is listed as a difference but both answer {sim.answer!r}")
    assert not unlisted and not stale, "\n".join(unlisted + stale)


def test_the_start_up_text_is_the_firmwares_line_for_line(sessions):
    firmware, by_kind = sessions
    simulated, emulated = (by_kind[kind][0] for kind in KINDS)
    # The build's own lines differ by build (the maker's 3.2.0 release against ours from its tag):
    # the date and free memory; every other line, and each line's end, is compared.
    build = re.compile(rb"^(Compiled: |echo: Free Memory: ).*$", re.M)
    assert build.sub(rb"\1", simulated) == build.sub(rb"\1", emulated)
    assert START_TEXT[firmware][0].encode() in emulated


def test_the_g0_answer_leaves_while_the_arm_moves_on_3_2_0_and_at_the_end_on_4_x(tmp_path):
    # ok's timing, not its bytes: 3.2.0 answers once its last segment is queued (the arm still
    # moving), 4.x once the arm is idle. Measured against the body on both.
    for firmware, moving_at_ok in (("3.2.0", True), ("4.10.0", False)):
        for kind in KINDS:
            with served(kind, firmware, tmp_path, SimulatedArm()) as (arm, _, wire):
                wire.ask(1, "G0 X200 Y120 Z120 F20000")
                before = arm.physical_angles()
                time.sleep(0.3)
                # 3.2.0's ok leads the end by ~0.1 s: the last tenth of a degree or so is still to go
                assert (np.abs(arm.physical_angles() - before).max() > 0.05) == moving_at_ok, (firmware, kind)


FLOOD = ["#1 G0 X200 Y100 Z100 F10000", *[f"#{k} P2203" for k in range(2, 10)], "#10 G0 X200 Y0 Z100 F10000",
         *[f"#{k} P2234" for k in range(11, 16)]]


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_a_flood_of_lines_is_answered_as_the_firmware_answers_it(tmp_path, firmware):
    # 15 lines at once behind a long move: 3.2.0 reads nothing while the G0 waits for its planner,
    # so its 64-byte ring keeps what fits and loses the rest; 4.x answers the queries at once and
    # the moves when the arm is idle. Which lines are answered, in which order, byte for byte.
    answers = {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (_, _, wire):
            wire.read_for(0.5)
            since = len(wire.raw)
            wire.serial.write(("\n".join(FLOOD) + "\n").encode())
            wire.until(rb"\$10 ok" if firmware == "4.10.0" else rb"\$8 ok[^\n]*\n", 30.0, since)
            wire.read_for(1.0)
            answers[kind] = wire.raw[since:]
    if firmware == "4.10.0":
        assert answers["simulator"] == answers["emulated"]
        return
    # 3.2.0: a run of the first lines, the rest lost. Where the run ends depends on the milliseconds
    # the firmware spends before the G0 holds its loop (its first segments, ~18 ms), which the
    # simulator does not model: one line either way is the stated tolerance.
    ids = {kind: [int(i) for i in re.findall(rb"\$(\d+) ", answer)] for kind, answer in answers.items()}
    for kind, answered in ids.items():
        assert answered == list(range(1, len(answered) + 1)), (kind, answered)
    assert abs(len(ids["simulator"]) - len(ids["emulated"])) <= 1, ids
    shorter = min(answers.values(), key=len)
    assert all(answer.startswith(shorter) for answer in answers.values())


def test_a_quick_stop_mid_move_on_3_2_0_acts_where_the_firmware_acts(tmp_path):
    # M2000 sent 1 s into a 10 s G0: 3.2.0 reads it only once the G0's last segment is queued (its
    # loop is held until then), answers it, and empties its planner: the arm stops a planner's
    # look-ahead (~0.1 s of motion) short of the target. Same bytes, same place within 1 mm.
    stopped = {}
    for kind in KINDS:
        with served(kind, "3.2.0", tmp_path, SimulatedArm()) as (arm, _, wire):
            wire.ask(1, "G0 X150 Y-150 Z100 F20000")
            wire.ask(2, "G2203")
            since = wire.send("#3 G0 X150 Y150 Z100 F3000")
            time.sleep(1.0)
            wire.serial.write(b"#4 M2000\n")
            wire.until(rb"\$4 [^\n]*\n", 30.0, since)
            time.sleep(0.5)
            assert wire.raw[since:].startswith(b"$3 ok \r\n$4 ok\n"), (kind, wire.raw[since:])
            stopped[kind] = arm.true_tool_point()
    assert stopped["emulated"][1] < 150.0 - 0.5  # short of the target: the planner was emptied
    assert stopped["simulator"] == pytest.approx(stopped["emulated"], abs=1.0)


# A grid over and beyond the reach (x, y, z mm): the minimum radius, the top, the bottom, the far edge.
GRID = [(x, y, z) for x in (40.0, 120.0, 200.0, 280.0, 360.0) for y in (-150.0, 0.0, 150.0)
        for z in (-120.0, -40.0, 60.0, 160.0, 220.0)]


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_reach_decisions_over_a_grid_of_targets_are_the_firmwares(tmp_path, firmware):
    # M2222: whether the firmware would go there (its IK and its limits), asked for 75 targets
    # (4.x reads a P too: 0 Cartesian, 1 polar; without it E21).
    mode = " P0" if firmware.startswith("4.") else ""
    decided = {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (_, _, wire):
            decided[kind] = [wire.ask(k + 1, f"M2222 X{x:g} Y{y:g} Z{z:g}{mode}") for k, (x, y, z) in enumerate(GRID)]
    differing = [(target, decided["simulator"][k], decided["emulated"][k]) for k, target in enumerate(GRID)
                 if decided["simulator"][k] != decided["emulated"][k]]
    assert differing == []
    assert {"ok V1", "ok V0"} <= set(decided["emulated"])  # the grid reaches past the reach, both ways


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_detach_a_hand_move_and_attach_are_answered_and_read_as_the_firmware_does(tmp_path, firmware):
    # M2019 lets the body go; a hand moves it; P2200 reads it there; M17 holds it again and the next
    # G0 starts from where the hand left it (the firmware re-reads its sensors at attach).
    seen = {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (arm, _, wire):
            replies = [wire.ask_raw(1, "M2019")]
            deadline = time.monotonic() + 5.0
            while any(arm.motors_on[:3]) and time.monotonic() < deadline:
                time.sleep(0.05)
            arm.move_by_hand(110.0, 80.0, 45.0)
            time.sleep(0.2)
            replies.append(wire.ask_raw(2, "P2200"))
            replies.append(wire.ask_raw(3, "M17", 10.0))
            replies.append(wire.ask_raw(4, "G0 X200 Y0 Z100 F5000"))
            wire.ask(5, "G2203" if firmware == "3.2.0" else "P2203", 20.0)
            deadline = time.monotonic() + 10.0
            last = arm.physical_angles()
            while time.monotonic() < deadline:
                time.sleep(0.3)
                if np.array_equal(last, arm.physical_angles()):
                    break
                last = arm.physical_angles()
            seen[kind] = replies, arm.physical_angles()
    for sim_reply, emulated_reply in zip(seen["simulator"][0], seen["emulated"][0]):
        assert _same(sim_reply, emulated_reply, SENSED), (sim_reply, emulated_reply)
    assert seen["simulator"][1] == pytest.approx(seen["emulated"][1], abs=0.15)  # the same joints after the G0


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_the_pump_s_current_sense_is_read_as_the_firmware_reads_it_free_and_sealed(tmp_path, firmware):
    # Both firmwares tell the pump's state from its current on A9 (which simavr's ADC does not
    # hold: the board answers it): working while it runs free, grabbing once the cup is sealed.
    answers = {}
    for kind in KINDS:
        arm = SimulatedArm()
        with served(kind, firmware, tmp_path, arm) as (_, _, wire):
            wire.ask(1, "M2231 V1")
            free = _answer(wire, "#2 P2231")
            arm.tip_switch = True  # the cup pressed onto something: sealed
            wire.read_for(0.3)  # the tip switch's own report (3.2.0) comes and goes first
            sealed = _answer(wire, "#3 P2231")
            wire.ask(4, "M2231 V0")
            answers[kind] = tuple(re.sub(rb"(?m)^@[^\n]*\n", b"", a) for a in (free, sealed))
    assert answers["simulator"] == answers["emulated"]
    assert b"ok V1" in answers["emulated"][0] and b"ok V2" in answers["emulated"][1]


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_the_tip_switch_is_read_and_reported_as_the_firmware_does(tmp_path, firmware):
    # P2233 open and pressed, and what the board says on its own when the switch changes (@6).
    seen = {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (arm, _, wire):
            answers = [wire.ask_raw(1, "P2233")]
            wire.read_for(0.3)
            since = len(wire.raw)
            arm.tip_switch = True
            wire.read_for(0.5)
            answers.append(wire.raw[since:])  # on its own: a report of the change, or nothing
            answers.append(wire.ask_raw(2, "P2233"))
            arm.tip_switch = False
            wire.read_for(0.5)
            seen[kind] = answers
    assert seen["simulator"] == seen["emulated"]
    assert seen["emulated"][0] != seen["emulated"][2]  # open, then pressed


def test_a_4_x_reset_byte_mid_move_stops_where_the_firmware_stops_and_says_the_same(tmp_path):
    # 0x18 (Grbl's soft reset) 1 s into a long G0: the motion halts at once; what the board prints
    # then, and where the arm stands, against the firmware itself.
    stopped, said = {}, {}
    for kind in KINDS:
        with served(kind, "4.10.0", tmp_path, SimulatedArm()) as (arm, _, wire):
            wire.ask(1, "G0 X150 Y-150 Z100 F30")
            since = wire.send("#2 G0 X150 Y150 Z100 F30")
            time.sleep(1.0)
            wire.serial.write(b"\x18")
            wire.read_for(1.5)
            said[kind] = wire.raw[since:]
            stopped[kind] = arm.true_tool_point()
            assert wire.ask(3, "P2203", 10.0) == "ok V4.10.0"  # the board answers again
    assert _same(said["simulator"], said["emulated"], SENSED), said
    assert -149.0 < stopped["emulated"][1] < 140.0  # on the way
    assert stopped["simulator"] == pytest.approx(stopped["emulated"], abs=3.0)


def test_more_than_20_moves_before_the_arm_is_idle_put_4_x_replies_out_of_step_as_the_firmware_does(tmp_path):
    # 25 moves without ids and one with, all run before the arm is next idle: 4.x's 20 reply slots
    # are lapped; at idle one pass prints all 20 (the lapped ones' replies two to a slot) and stops
    # where it began, six slots behind where new lines go. The next G/M replies then wait until 15
    # lines have come (the 15th is printed alone), and those before it five lines later.
    # Slow moves (F20: about 0.1 s each) sent every 50 ms keep the arm busy and the planner short of full.
    circle = [f"G0 X{200 + 30 * np.cos(a):.2f} Y{30 * np.sin(a):.2f} Z100 F20"
              for a in np.linspace(0.0, 2 * np.pi, 25, endpoint=False)]
    answers = {}
    for kind in KINDS:
        with served(kind, "4.10.0", tmp_path, SimulatedArm()) as (_, _, wire):
            assert wire.ask(1, "G0 X200 Y0 Z100 F10000", 20.0) == "ok"
            for line in circle:
                wire.serial.write(line.encode() + b"\n")
                time.sleep(0.05)
            since = wire.send("#2 G0 X200 Y0 Z100 F10000")
            wire.until(rb"\$2 ok\n", 30.0, since)
            wire.read_for(0.5)
            for n in range(3, 24):  # harmless G/M lines (report-when-stopped off), each given a moment
                wire.send(f"#{n} M2122 V0")
                wire.read_for(0.15)
            wire.read_for(0.5)
            answers[kind] = re.sub(rb"@[^\n]*\n", b"", wire.raw[since:])
    ids = [int(i) for i in re.findall(rb"\$(\d+) ", answers["emulated"])]
    assert ids[:2] == [2, 17] and sorted(ids[2:]) == list(range(3, 17)) + list(range(18, 23)), ids
    assert answers["simulator"] == answers["emulated"]


def test_4_x_status_door_and_resume_bytes_at_rest_are_answered_as_the_firmware_answers_them(tmp_path):
    # `?` prints Grbl's status line (state and step counters), `@` holds as a safety door does,
    # `~` resumes; a query after them shows the board still answers. Bytes compared, numbers within
    # what the sensors leave (the counters are planner units of 80 degrees: far within).
    said = {}
    for kind in KINDS:
        with served(kind, "4.10.0", tmp_path, SimulatedArm()) as (_, _, wire):
            wire.read_for(0.5)
            since = len(wire.raw)
            for byte in (b"?", b"@", b"~"):
                wire.serial.write(byte)
                wire.read_for(0.5)
            assert wire.ask(1, "P2203", 10.0) == "ok V4.10.0"
            said[kind] = re.sub(rb"@[0-9][^\n]*\n", b"", wire.raw[since:])
    assert _same(said["simulator"], said["emulated"], SENSED), said


def _lines(raw: bytes) -> bytes:
    """What came, without the position reports (their timing is the sensors' and the loop's)."""
    return re.sub(rb"@3 [^\n]*\n", b"", raw)


def test_3_2_0_refuses_a_straight_move_through_its_minimum_radius_as_the_firmware_does(tmp_path):
    # routine_valid: a G0 whose XY line passes the base's axis closer than the minimum radius is
    # refused (E26) where both its ends are in reach; the position stays where it was.
    stream = ["G0 X150 Y-150 Z100 F5000", "G2203", "G0 X20 Y150 Z100 F5000", "G2203",
              "G0 X120 Y-160 Z150 F5000", "G0 X100 Y-180 Z0 F5000", "P2220"]
    said = {}
    for kind in KINDS:
        with served(kind, "3.2.0", tmp_path, SimulatedArm()) as (_, _, wire):
            wire.read_for(0.5)
            since = len(wire.raw)
            replies = [wire.ask(n, line, 20.0) for n, line in enumerate(stream, start=1)]
            assert replies[4].startswith("ok E26") and replies[5].startswith("ok E26"), replies
            said[kind] = _lines(wire.raw[since:])
    assert _same(said["simulator"], said["emulated"], SENSED), said


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_without_12_v_a_move_is_answered_nothing_turns_and_the_power_is_reported_as_the_firmware_does(tmp_path,
                                                                                                    firmware):
    said, moved = {}, {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (arm, _, wire):
            assert wire.ask(1, "G0 X200 Y0 Z100 F3000", 20.0).startswith("ok")
            wire.read_for(1.0)
            since = len(wire.raw)
            arm.power = False
            wire.read_for(1.0)
            before = arm.true_tool_point()
            wire.ask(2, "G0 X200 Y60 Z120 F3000", 20.0)
            wire.read_for(1.5)
            moved[kind] = float(np.linalg.norm(arm.true_tool_point() - before))
            arm.power = True
            wire.read_for(1.0)
            said[kind] = _lines(wire.raw[since:])
    assert moved == {kind: pytest.approx(0.0, abs=0.05) for kind in KINDS}, moved
    assert _same(said["simulator"], said["emulated"], SENSED), said


def test_3_2_0_reports_the_base_buttons_after_m2213_v0_as_the_firmware_does(tmp_path):
    said = {}
    for kind in KINDS:
        with served(kind, "3.2.0", tmp_path, SimulatedArm()) as (arm, port, wire):
            press = port.press if kind == "emulated" else arm.press
            assert wire.ask(1, "M2213 V0") == "ok"
            since = len(wire.raw)
            for button, long in ((Button.MENU, False), (Button.PLAY, False), (Button.MENU, True), (Button.PLAY, True)):
                at = len(wire.raw)
                press(button, long=long)
                wire.until(rb"@4 B%d V%d\r\n" % (button, 2 if long else 1), 10.0, at)
            wire.read_for(0.5)
            said[kind] = _lines(wire.raw[since:])
    assert said["simulator"] == said["emulated"]


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_the_motion_finished_report_comes_once_after_a_move_as_the_firmwares(tmp_path, firmware):
    # M2122 V1: `@9 V0` when the planner runs dry, from the stepper interrupt.
    said = {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (_, _, wire):
            assert wire.ask(1, "M2122 V1") == "ok"
            since = wire.send("#2 G0 X200 Y60 Z120 F3000")
            wire.until(rb"@9 V0", 20.0, since)
            wire.read_for(1.0)
            said[kind] = sorted(_lines(wire.raw[since:]).split(b"\n"))
    assert said["simulator"] == said["emulated"], said
    assert [line.rstrip(b"\r") for line in said["emulated"]].count(b"@9 V0") == 1


def test_3_2_0_moves_take_the_firmwares_time_with_the_default_f_and_in_another_modes_acceleration(tmp_path):
    # F is modal from 1500 at boot, the acceleration 200 deg/s^2 in normal mode and 25 in the
    # others (laser: M2400 S1): each move takes the firmware's time, within 10 % (a reply's timing
    # on the emulated board).
    moves = [("G0 X200 Y90 Z120", None), ("G0 X200 Y-40 Z120 F3000", "M2400 S1")]
    took = {}
    for kind in KINDS:
        with served(kind, "3.2.0", tmp_path, SimulatedArm()) as (_, _, wire):
            wire.read_for(0.5)
            n = 0
            for move, before in moves:
                if before:
                    n += 1
                    assert wire.ask(n, before).startswith("ok")
                start = time.monotonic()
                assert wire.ask(n + 1, move, 30.0).startswith("ok")
                assert wire.ask(n + 2, "G2203", 30.0).startswith("ok")
                n += 2
                took[kind, move] = time.monotonic() - start
    for move, _ in moves:
        assert took["simulator", move] == pytest.approx(took["emulated", move], rel=0.1), took
    assert took["emulated", moves[0][0]] > 1.0  # F1500 is slow: not the F of a move before
    assert took["emulated", moves[1][0]] > 1.0  # 25 deg/s^2: F3000 is not reached


@pytest.mark.parametrize("firmware", list(STREAMS))
def test_a_stream_of_short_moves_is_joined_and_takes_the_firmwares_time(tmp_path, firmware):
    # Twelve short moves sent at once (3.2.0 with ids, two in flight: within its 64-byte ring
    # while a G0 holds its loop; 4.x without, as a trajectory's): the planner joins them; the
    # whole takes the firmware's time.
    moves = [f"G0 X{170 + 4 * k} Y{20 * (k % 2)} Z100 F6000" for k in range(1, 13)]
    took = {}
    for kind in KINDS:
        with served(kind, firmware, tmp_path, SimulatedArm()) as (arm, _, wire):
            assert wire.ask(1, "G0 X170 Y0 Z100 F6000", 20.0).startswith("ok")
            wire.read_for(1.0)
            start = time.monotonic()
            if firmware == "3.2.0":
                for k, move in enumerate(moves, start=2):
                    if k >= 4:
                        wire.until(rb"\$%d ok" % (k - 2), 20.0)
                    wire.send(f"#{k} {move}")
                wire.until(rb"\$%d ok" % (len(moves) + 1), 20.0)
                assert wire.ask(99, "G2203", 30.0).startswith("ok")
            else:
                for move in moves:  # a line at a time: 12 at once would overflow its 128-byte buffer
                    wire.serial.write(move.encode() + b"\n")
                    time.sleep(0.02)
                assert wire.ask(99, moves[-1], 30.0).startswith("ok")  # answered once the arm is idle
            took[kind] = time.monotonic() - start
    assert took["simulator"] == pytest.approx(took["emulated"], rel=0.15), took


def test_a_3_2_0_boot_without_12_v_says_so_and_reads_no_encoders_as_the_firmware_does(tmp_path):
    # update_current_pos at boot finds no power: `No Power Connected!`, the angles stay 0, 0, 0;
    # once the power is back, M17 reads the encoders.
    said = {}
    for kind in KINDS:
        arm = SimulatedArm()
        arm.power = False
        link = tmp_path / f"tty-nopower-{kind}"
        port = EmulatedPort(arm, link, firmware="3.2.0") if kind == "emulated" else \
            SimulatedPort(arm, link, line_timing=True, firmware="3.2.0")
        if kind == "emulated":
            port.say = lambda line: None
        with port:
            wire = Wire(str(port.link_path))
            try:
                wire.until(rb"No Power Connected!", 30.0)
                wire.read_for(1.0)
                assert wire.ask(1, "P2220", 10.0)
                arm.power = True
                wire.until(rb"@5 V1", 10.0)
                assert wire.ask(2, "M17", 10.0).startswith("ok")
                wire.ask(3, "P2220", 10.0)
                said[kind] = _lines(wire.raw)
            finally:
                wire.close()
    assert b"No Power Connected!" in said["emulated"], said
    boots = {kind: text[text.index(b"No Power"):] for kind, text in said.items()}  # the banner before differs
    assert _same(boots["simulator"], boots["emulated"], SENSED), boots

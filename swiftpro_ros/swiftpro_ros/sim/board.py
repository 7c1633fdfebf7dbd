"""The emulated board (``emulator/swiftpro_board.c`` on libsimavr), as Python sees it: a firmware
image run cycle by cycle, its UART0 bytes, its steppers' steps, and the levels of its inputs.

Where the pieces come from: the library is built by ``make`` into ``.build/board/`` where simavr's
headers are installed (Debian: ``simavr libsimavr-dev``), or found at ``SWIFTPRO_BOARD_LIB``; the
maker's images are read from ``SWIFTPRO_FIRMWARE_DIR``, by default ``../shared/firmware`` beside
the project, never copied into it (GPL). ``missing()`` says in one line what is not there.
"""
from __future__ import annotations

import ctypes
import os
import struct
from pathlib import Path

from swiftpro_ros.errors import SimulatorError

CLOCK_HZ = 16_000_000
ROOT = Path(__file__).resolve().parents[3]  # the repository
# The images, by firmware generation (docs/board.md: where each comes from).
IMAGES = {"3.2.0": "firmware-3.2.0.elf", "4.10.0": "uArmPro_V4.10.0_release_20220610.hex"}


def library_path() -> Path:
    return Path(os.environ.get("SWIFTPRO_BOARD_LIB", ROOT / ".build" / "board" / "libswiftpro_board.so"))


def firmware_dir() -> Path:
    return Path(os.environ.get("SWIFTPRO_FIRMWARE_DIR", ROOT.parent / "shared" / "firmware"))


def image_path(version: str) -> Path:
    if version not in IMAGES:
        raise SimulatorError(f"no image of firmware {version} (known: {', '.join(IMAGES)})")
    return firmware_dir() / IMAGES[version]


def missing(versions: tuple[str, ...] = tuple(IMAGES)) -> str:
    """What the emulated board lacks here, in one line (empty: nothing)."""
    if not library_path().exists():
        return (f"no emulated board library {library_path()} (install simavr and libsimavr-dev, then make; "
                "or set SWIFTPRO_BOARD_LIB)")
    absent = [str(image_path(v)) for v in versions if not image_path(v).exists()]
    if absent:
        return f"no firmware image {', '.join(absent)} (set SWIFTPRO_FIRMWARE_DIR; docs/board.md says how to get them)"
    return ""


def _load() -> ctypes.CDLL:
    path = library_path()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as error:
        raise SimulatorError(f"cannot load the emulated board {path}: {error}") from None
    void_p, u64, i32 = ctypes.c_void_p, ctypes.c_uint64, ctypes.c_int
    signatures = {
        "board_open": (void_p, [ctypes.c_char_p, ctypes.c_char_p, i32]),
        "board_close": (None, [void_p]),
        "board_reset": (None, [void_p]),
        "board_run": (u64, [void_p, u64]),
        "board_cycle": (u64, [void_p]),
        "board_uart_take": (i32, [void_p, ctypes.c_char_p, i32]),
        "board_uart_give": (i32, [void_p, ctypes.c_char_p, i32]),
        "board_uart_pending": (i32, [void_p]),
        "board_steps": (None, [void_p, ctypes.POINTER(ctypes.c_int32)]),
        "board_enabled": (i32, [void_p]),
        "board_set_counts": (None, [void_p, ctypes.POINTER(ctypes.c_uint16)]),
        "board_sensor_transactions": (ctypes.c_uint32, [void_p, i32]),
        "board_set_pin": (i32, [void_p, ctypes.c_char, i32, i32]),
        "board_output": (i32, [void_p, ctypes.c_char, i32]),
        "board_set_adc_mv": (None, [void_p, i32, i32]),
        "board_eeprom_write": (i32, [void_p, i32, ctypes.c_char_p, i32]),
        "board_eeprom_read": (i32, [void_p, i32, ctypes.c_char_p, i32]),
        "board_data": (ctypes.c_uint8, [void_p, ctypes.c_uint16]),
        "board_servo_pulse_us": (ctypes.c_uint32, [void_p]),
    }
    for name, (result, arguments) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = result, arguments
    return lib


class Board:
    """One emulated ATmega2560 at 16 MHz running ``image`` (.hex or .elf); not thread-safe: one
    owner drives it (``sim/emulated.py``)."""

    def __init__(self, image: str | os.PathLike[str]) -> None:
        self._lib = _load()
        error = ctypes.create_string_buffer(256)
        self._handle = self._lib.board_open(str(image).encode(), error, len(error))
        if not self._handle:
            raise SimulatorError(error.value.decode(errors="replace") or f"cannot run {image}")
        self._buffer = ctypes.create_string_buffer(65536)

    def close(self) -> None:
        if self._handle:
            self._lib.board_close(self._handle)
            self._handle = None

    def reset(self) -> None:
        """The reset line pulled: the core restarts; the EEPROM and the steps counted stay."""
        self._lib.board_reset(self._handle)

    def run(self, cycles: int) -> int:
        """Run at least ``cycles``; the cycle count after (``SimulatorError`` once the core stopped)."""
        now = self._lib.board_run(self._handle, cycles)
        if now == 0:
            raise SimulatorError("the emulated core stopped (the firmware crashed or ended)")
        return now

    @property
    def cycle(self) -> int:
        return self._lib.board_cycle(self._handle)

    @property
    def seconds(self) -> float:
        """The board's own time since power-up."""
        return self.cycle / CLOCK_HZ

    def take_output(self) -> bytes:
        """Bytes the firmware sent on UART0 since the last call."""
        n = self._lib.board_uart_take(self._handle, self._buffer, len(self._buffer))
        return self._buffer.raw[:n]

    def give_input(self, data: bytes) -> int:
        """Bytes for the firmware's UART0 (delivered as fast as its receiver takes them); how many fit."""
        return self._lib.board_uart_give(self._handle, data, len(data))

    @property
    def input_pending(self) -> int:
        return self._lib.board_uart_pending(self._handle)

    def steps(self) -> tuple[int, int, int]:
        """Signed steps each motor (base, lower arm, upper arm) made since power-up (DIR high: +)."""
        out = (ctypes.c_int32 * 3)()
        self._lib.board_steps(self._handle, out)
        return out[0], out[1], out[2]

    def enabled(self) -> tuple[bool, bool, bool]:
        """Whether each motor's driver is enabled (its EN pin high)."""
        bits = self._lib.board_enabled(self._handle)
        return bool(bits & 1), bool(bits & 2), bool(bits & 4)

    def set_counts(self, counts: tuple[int, int, int]) -> None:
        """The 12-bit angle each sensor (base, lower arm, upper arm) reads."""
        self._lib.board_set_counts(self._handle, (ctypes.c_uint16 * 3)(*(int(c) & 0x0FFF for c in counts)))

    def sensor_transactions(self, sensor: int) -> int:
        """How many reads addressed the sensor (0 base, 1 lower arm, 2 upper arm)."""
        return self._lib.board_sensor_transactions(self._handle, sensor)

    def set_pin(self, port: str, bit: int, level: bool) -> None:
        if self._lib.board_set_pin(self._handle, port.encode(), bit, int(level)) != 0:
            raise ValueError(f"no pin P{port}{bit}")

    def output(self, port: str, bit: int) -> int | None:
        """The level the firmware drives on a pin; None where the pin is an input."""
        level = self._lib.board_output(self._handle, port.encode(), bit)
        if level == -2:
            raise ValueError(f"no pin P{port}{bit}")
        return None if level < 0 else level

    def set_adc_mv(self, channel: int, millivolts: int) -> None:
        self._lib.board_set_adc_mv(self._handle, channel, int(millivolts))

    def write_eeprom(self, address: int, data: bytes) -> None:
        if self._lib.board_eeprom_write(self._handle, address, data, len(data)) != 0:
            raise SimulatorError(f"cannot write {len(data)} EEPROM bytes at {address}")

    def read_eeprom(self, address: int, count: int) -> bytes:
        out = ctypes.create_string_buffer(count)
        if self._lib.board_eeprom_read(self._handle, address, out, count) != 0:
            raise SimulatorError(f"cannot read {count} EEPROM bytes at {address}")
        return out.raw

    def servo_pulse_us(self) -> int:
        """The last pulse the firmware drove in software on the wrist servo's line (PH3), us; 0: none."""
        return int(self._lib.board_servo_pulse_us(self._handle))

    def data(self, address: int) -> int:
        """A byte of the data space (registers, I/O, RAM) as the firmware reads it."""
        return int(self._lib.board_data(self._handle, address))


def float_bytes(value: float) -> bytes:
    """A float as avr-gcc stores it (IEEE 754 single, little-endian)."""
    return struct.pack("<f", value)

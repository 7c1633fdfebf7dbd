"""The maker's own uArm-Python-SDK example scripts, unchanged (``third_party/uArm-Python-SDK``), run
against the maker's firmware itself on the emulated board moving the simulated body, both
generations (``tools/sdk_examples.py``). Skipped, with one line, where simavr or the images are
missing."""
import importlib.util
import tempfile
from pathlib import Path

import pytest

from swiftpro_ros.sim import board
from swiftpro_ros.sim.arm import SimulatedArm
from swiftpro_ros.sim.emulated import EmulatedPort

MISSING = board.missing()
pytestmark = pytest.mark.skipif(bool(MISSING), reason=MISSING)

TOOL = Path(__file__).parent.parent / "tools" / "sdk_examples.py"
_spec = importlib.util.spec_from_file_location("sdk_examples", TOOL)
sdk_examples = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sdk_examples)
EXAMPLES = sdk_examples.VENDORED_SDK / "examples" / "api" / "single"


@pytest.mark.parametrize("script", list(sdk_examples.SCRIPTS))
@pytest.mark.parametrize("firmware", ["3.2.0", "4.10.0"])
@pytest.mark.timeout(200)  # the longest scripts sleep a minute while the arm reports
def test_the_makers_example_script_runs_unchanged_against_the_firmware_itself(firmware, script):
    with tempfile.TemporaryDirectory() as folder, \
            EmulatedPort(SimulatedArm(), Path(folder) / "tty", firmware=firmware) as port:
        port.say = lambda line: None
        passed, said = sdk_examples.run_script(EXAMPLES / f"{script}.py", port.device_path,
                                               sdk_examples.SCRIPTS[script])
    assert passed, said


def test_the_tool_refuses_a_folder_that_is_no_sdk_checkout(tmp_path, capsys):
    assert sdk_examples.main([str(tmp_path)]) == 2
    assert "is no uArm-Python-SDK checkout" in capsys.readouterr().err

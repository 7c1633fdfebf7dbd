"""The CI script is what lands a change: it must parse, and it must run the README's test command."""
import subprocess
from pathlib import Path

CI_RUN = Path(__file__).resolve().parent.parent / ".ci" / "run"


def test_ci_script_parses_as_bash() -> None:
    result = subprocess.run(["bash", "-n", str(CI_RUN)], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, result.stderr


def test_ci_script_ends_by_running_make_test() -> None:
    commands = [line.strip() for line in CI_RUN.read_text().splitlines()
                if line.strip() and not line.lstrip().startswith("#")]
    assert commands[-1] == "make test"
    assert "set -euo pipefail" in commands

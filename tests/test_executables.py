"""One naming convention for the executables: snake_case, as ROS 2 names them; the two hyphenated
names of earlier releases are aliases of their snake_case twins."""
import re
import subprocess
import sys
import tomllib
from pathlib import Path

SCRIPTS = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
ALIASES = {"swiftpro-sim": "swiftpro_sim", "swiftpro-calibrate": "swiftpro_calibrate"}


def test_every_executable_is_snake_case_or_an_alias_of_one():
    for name, target in SCRIPTS.items():
        if name in ALIASES:
            assert SCRIPTS[ALIASES[name]] == target, name
        else:
            assert re.fullmatch(r"swiftpro(_[a-z0-9]+)*", name), name


def test_the_old_names_still_run():
    for old in ALIASES:
        result = subprocess.run([str(Path(sys.executable).parent / old), "--help"], capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 0 and "usage:" in result.stdout, old

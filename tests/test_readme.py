"""The README's shell blocks do what they say when pasted into a terminal."""
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def shell_blocks() -> list[list[str]]:
    return [block.splitlines() for block in re.findall(r"```sh\n(.*?)```", README.read_text(), re.S)]


def test_no_block_waits_for_the_servers_it_started_in_the_background():
    # A bare `wait` waits for every background job: the simulators and drivers, which never end.
    for lines in shell_blocks():
        servers = any(re.search(r"\b(swiftpro_sim|swiftpro_bringup|swiftpro_\w+_node|swiftpro_view)\b.*&\s*$", line)
                      for line in lines)
        bare = [line for line in lines if re.search(r"(^|;|&&)\s*wait\s*(#.*)?$", line)]
        assert not (servers and bare), bare

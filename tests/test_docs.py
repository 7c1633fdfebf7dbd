"""The docs say what the code does: every node's parameters as it declares them, links that lead
somewhere, a README a new reader gets through in five minutes."""
from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NODES = ROOT / "swiftpro_ros" / "swiftpro_ros" / "nodes"
ROS_API = ROOT / "docs" / "ros-api.md"
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]


def declared_parameters() -> dict[str, dict[str, object]]:
    """Per node name (its ``super().__init__`` name), each parameter it declares and its default."""
    found: dict[str, dict[str, object]] = {}
    for path in sorted(NODES.glob("*.py")):
        module = importlib.import_module(f"swiftpro_ros.nodes.{path.stem}")
        for cls in [n for n in ast.parse(path.read_text()).body if isinstance(n, ast.ClassDef)]:
            calls = [n for n in ast.walk(cls) if isinstance(n, ast.Call)]
            names = [_node_name(c.args[0], cls) for c in calls if _is_super_init(c) and c.args]
            names = [name for name in names if name]
            if not names:
                continue
            parameters = found.setdefault(names[0], {})
            for call in calls:
                arguments = _declared(call)
                if arguments is not None:
                    name, default = arguments
                    parameters[name] = _value(default, module)
    return found


def _node_name(argument: ast.expr, cls: ast.ClassDef) -> str | None:
    """The name a node class gives ``Node.__init__``: a string, or its ``__init__``'s argument's default."""
    if isinstance(argument, ast.Constant) and isinstance(argument.value, str):
        return argument.value
    init = next((f for f in cls.body if isinstance(f, ast.FunctionDef) and f.name == "__init__"), None)
    if isinstance(argument, ast.Name) and init is not None:
        arguments = init.args.args[len(init.args.args) - len(init.args.defaults):]
        defaults = {a.arg: d for a, d in zip(arguments, init.args.defaults)}
        default = defaults.get(argument.id)
        if isinstance(default, ast.Constant) and isinstance(default.value, str):
            return default.value
    return None


def _is_super_init(call: ast.Call) -> bool:
    return (isinstance(call.func, ast.Attribute) and call.func.attr == "__init__"
            and isinstance(call.func.value, ast.Call) and getattr(call.func.value.func, "id", "") == "super")


def _declared(call: ast.Call) -> tuple[str, ast.expr] | None:
    """``declare(self, "name", default, ...)`` or ``self.declare_parameter("name", default, ...)``."""
    if isinstance(call.func, ast.Name) and call.func.id == "declare" and len(call.args) >= 3:
        name, default = call.args[1], call.args[2]
    elif isinstance(call.func, ast.Attribute) and call.func.attr == "declare_parameter" and len(call.args) >= 2:
        name, default = call.args[0], call.args[1]
    else:
        return None
    assert isinstance(name, ast.Constant), f"a parameter declared under a computed name: {ast.dump(name)}"
    return name.value, default


def _value(node: ast.expr, module: object) -> object:
    if isinstance(node, ast.Name):
        return getattr(module, node.id, "<argument>")  # a constructor's argument: its default is said in words
    try:
        return ast.literal_eval(node)
    except ValueError:
        return "<computed>"


def documented_parameters() -> dict[str, dict[str, str]]:
    """Per ``### `node` `` heading of docs/ros-api.md, its table's parameters and their defaults."""
    found: dict[str, dict[str, str]] = {}
    node = None
    for line in ROS_API.read_text().splitlines():
        heading = re.match(r"^### `(\w+)`", line)
        if heading:
            node = heading.group(1)
            found[node] = {}
        elif node and (row := re.match(r"^\| `(\w+)` \| ([^|]*) \|", line)):
            found[node][row.group(1)] = row.group(2).strip()
        elif line.startswith("## "):
            node = None
    return found


def _same_default(documented: str, declared: object) -> bool:
    text = documented.strip("`")
    if isinstance(declared, bool):
        return text.lower() == str(declared).lower()
    if isinstance(declared, (int, float)):
        return float(text) == float(declared)
    if isinstance(declared, list):
        return ast.literal_eval(text) == declared
    if declared in ("<argument>", "<computed>"):
        return True
    return text == declared or (documented == '""' and declared == "")


def test_every_node_s_parameters_are_documented_as_declared_with_their_defaults():
    declared, documented = declared_parameters(), documented_parameters()
    with_parameters = {name for name, parameters in declared.items() if parameters}
    assert with_parameters == set(documented), "nodes documented in docs/ros-api.md against nodes declaring parameters"
    for node in with_parameters:
        assert set(documented[node]) == set(declared[node]), node
        wrong = {name: (documented[node][name], declared[node][name]) for name in declared[node]
                 if not _same_default(documented[node][name], declared[node][name])}
        assert not wrong, f"{node}: documented default against declared: {wrong}"


def test_the_docs_test_finds_the_driver_s_parameters_in_the_code():
    # the parser above is what the check stands on: it must find what the driver is known to declare
    assert {"port", "baud", "speed", "calibration_file"} <= set(declared_parameters()["swiftpro_driver"])


def _anchors(text: str) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation but hyphens dropped, spaces to hyphens."""
    return {re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
            for heading in re.findall(r"^#+ (.*)$", text, re.M)}


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_relative_link_leads_to_a_file_and_heading_that_exist(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"^[a-z]+://", target):
            continue
        path, _, anchor = target.partition("#")
        linked = (page.parent / path).resolve() if path else page
        assert linked.exists(), f"{page.name}: {target}"
        if anchor and linked.suffix == ".md":
            assert anchor in _anchors(linked.read_text()), f"{page.name}: {target}: no such heading"


def test_the_readme_is_read_in_five_minutes_and_leads_to_what_a_new_user_looks_for():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    for wanted in ("make demo", "make test", "swiftpro stop", "Ctrl-C", "docs/cli.md#defaults",
                   "docs/view.md#what-the-colours-mean", "docs/tracker-free.md#step-by-step"):
        assert wanted in readme, wanted

"""Exceptions become exit codes in one place, cli.main: no verb maps an error to a code itself.

Parsed (ast) from every module under pronk_ros/cli: no ``sys.exit``/``parser.exit`` outside
the entry points, and no exception handler that returns anything but 0 (a stream verb that ends
on Ctrl-C with 0 is a normal end, not an error). The mapping itself is checked through
`pronk` by the verbs' tests (usage errors 2, user errors 1).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pronk_ros.cli

CLI = Path(pronk_ros.cli.__file__).parent
ENTRY_POINTS = {CLI / "__init__.py", CLI / "__main__.py"}


def offences(path: Path) -> list[str]:
    found = []
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr == "exit" and path not in ENTRY_POINTS):
            found.append(f"{path.name}:{node.lineno}: calls .exit()")
        if isinstance(node, ast.ExceptHandler):
            for inner in ast.walk(node):
                if isinstance(inner, ast.Return) and not (
                        isinstance(inner.value, ast.Constant) and inner.value.value in (0, None)):
                    found.append(f"{path.relative_to(CLI)}:{inner.lineno}: an exception "
                                 f"handler returns {ast.unparse(inner.value)}")
    return found


def test_only_main_maps_exceptions_to_exit_codes() -> None:
    found = [o for path in sorted(CLI.rglob("*.py")) if path not in ENTRY_POINTS
             for o in offences(path)]
    assert found == [], "\n".join(found)
    main = offences(CLI / "__init__.py")
    assert any("returns USAGE_ERROR" in o for o in main), main  # the check sees main's own

"""pronk interface list|packages|package|show on the installed interface packages."""

from __future__ import annotations

from pathlib import Path

import pytest

from pronk_ros.cli import main

SCHEMA = Path(__file__).parents[3] / "msgs_schema" / "msg"


def run_cli(capfd, *argv: str) -> tuple[int, str, str]:
    code = main(["interface", *argv])
    out, err = capfd.readouterr()
    return code, out, err


def test_list_has_the_suites_messages_and_the_standard_services(capfd) -> None:
    code, out, err = run_cli(capfd, "list")
    assert code == 0, err
    lines = out.splitlines()
    assert [line for line in lines if not line.startswith("    ")] == ["Messages:", "Services:",
                                                                      "Actions:"]
    messages = lines[1:lines.index("Services:")]
    assert messages == sorted(messages)
    assert {f"    pronk_msgs/msg/{path.stem}" for path in SCHEMA.glob("*.msg")} <= set(messages)
    code, out, err = run_cli(capfd, "list", "-s")
    assert code == 0 and out.startswith("Services:\n") and "/msg/" not in out, err
    assert "    std_srvs/srv/SetBool\n" in out


def test_package_and_packages(capfd) -> None:
    code, out, err = run_cli(capfd, "package", "pronk_msgs")
    assert (code, out) == (0, "".join(f"pronk_msgs/msg/{name}\n" for name in
                                      sorted(p.stem for p in SCHEMA.glob("*.msg")))), err
    code, out, err = run_cli(capfd, "packages", "-s")
    assert code == 0 and "std_srvs" in out.split() and "pronk_msgs" not in out.split(), err


@pytest.mark.parametrize("name", sorted(p.stem for p in SCHEMA.glob("*.msg")))
def test_show_prints_the_definition_the_package_was_built_from(name: str, capfd) -> None:
    code, out, err = run_cli(capfd, "show", f"pronk_msgs/msg/{name}")
    assert (code, out) == (0, (SCHEMA / f"{name}.msg").read_text()), err


def test_show_a_service_and_one_line_errors(capfd) -> None:
    code, out, err = run_cli(capfd, "show", "std_srvs/srv/SetBool")
    assert code == 0 and out.startswith("bool data") and "\n---\n" in out, err
    for argv, message in (
            (["show", "pronk_msgs/msg/Nope"],
             "unknown interface type 'pronk_msgs/msg/Nope': package 'pronk_msgs' has no msg "
             "'Nope'"),
            (["show", "ApexState"], "invalid interface type 'ApexState': expected pkg/msg/Type, "
                                    "pkg/srv/Type or pkg/action/Type"),
            (["package", "nope_msgs"], "unknown package 'nope_msgs' (`pronk interface "
                                       "packages` lists them)")):
        code, out, err = run_cli(capfd, *argv)
        assert (code, out, err) == (1, "", f"pronk interface: error: {message}\n")

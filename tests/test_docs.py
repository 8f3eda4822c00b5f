"""The repository's documentation stays inside the repository, and names what exists.

README.md and docs/*.md must not link or point to anything outside this repository: no paths
that climb out of it (``../``), no absolute filesystem paths (``/work/...``, ``/home/...``), no
home-relative paths, no URLs; every relative link must name a file or directory that exists,
and an anchor must name a heading of the linked page (GitHub's heading slugs). A module the docs
name in code (``pronk_ros/ros/topics.py``, ``core/slip.py``) must exist, and ``module.py: name``
must name a function, class or constant of it, so a module move or a rename updates the docs.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCUMENTS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])

#: Top-level directories of a filesystem: a path starting with one is outside the repository.
#: (Topic names such as /pronk/apex or /clock are not filesystem paths and stay allowed.)
FILESYSTEM_ROOTS = ("work", "home", "tmp", "usr", "opt", "etc", "var", "root", "mnt", "srv",
                    "proc", "sys", "dev", "bin", "sbin", "lib", "media", "run", "snap", "Users")
_ABSOLUTE = re.compile(rf"(?<![\w.~/-])/(?:{'|'.join(FILESYSTEM_ROOTS)})(?=/|\b)[^\s`)\]'\"]*")
_HOME = re.compile(r"(?<![\w/])~/[^\s`)\]'\"]*")
#: Web and file addresses (a Dask scheduler's tcp://HOST:PORT is an option value, not a link).
_URL = re.compile(r"\b(?:https?|ftp|file)://[^\s)>\]`]*|\bmailto:[^\s)>\]`]*|\bwww\.[\w-]+\.\w+",
                  re.IGNORECASE)
_PARENT = re.compile(r"(?<![\w.])(?:\.\./)+[^\s`)\]'\"#]*")
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)
_CODE = re.compile(r"(`+)(.+?)\1", re.DOTALL)
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REFERENCE = re.compile(r"^\s*\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+\"[^\"]*\")?\s*$", re.MULTILINE)
_HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.MULTILINE)


def _without_code(text: str) -> str:
    """The text with fenced blocks and code spans blanked (links inside them are not links)."""
    text = _FENCE.sub(lambda m: " " * len(m.group(0)), text)
    return _CODE.sub(lambda m: " " * len(m.group(0)), text)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    plain = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text only
    return re.sub(r"[^\w\- ]", "", plain.lower()).replace(" ", "-")


def anchors(text: str) -> set[str]:
    """The heading anchors of a Markdown page (repeated headings get -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for heading in _HEADING.findall(_FENCE.sub("", text)):
        base = slug(heading)
        count = seen.get(base, 0)
        seen[base] = count + 1
        out.add(base if count == 0 else f"{base}-{count}")
    return out


def _inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def problems(text: str, document: Path, root: Path = ROOT) -> list[str]:
    """What in ``text`` (the content of ``document``) points outside ``root`` or nowhere."""
    found = []
    for pattern, what in ((_ABSOLUTE, "absolute filesystem path"),
                          (_HOME, "home-relative path"), (_URL, "URL outside the repository")):
        found += [f"{what}: {m.group(0)}" for m in pattern.finditer(text)]
    for match in _PARENT.finditer(text):
        target = (document.parent / match.group(0)).resolve()
        if not _inside(target, root):
            found.append(f"path outside the repository: {match.group(0)}")
    prose = _without_code(text)
    targets = _LINK.findall(prose) + _REFERENCE.findall(prose)
    for target in targets:
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):
            continue  # reported as a URL above
        if target.startswith("/"):
            found.append(f"absolute link: {target}")
            continue
        name, _, anchor = target.partition("#")
        path = (document.parent / name).resolve() if name else document
        if not _inside(path, root):
            found.append(f"link outside the repository: {target}")
        elif not path.exists():
            found.append(f"link to a missing file: {target}")
        elif anchor and path.suffix == ".md" and anchor not in anchors(path.read_text()):
            found.append(f"link to a missing heading: {target}")
    return found


def test_the_documentation_exists() -> None:
    names = {p.relative_to(ROOT).as_posix() for p in DOCUMENTS}
    assert {"README.md", "docs/README.md", "docs/model.md", "docs/ros.md", "docs/bags.md",
            "docs/results.md"} <= names


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_documents_point_only_inside_the_repository(document: Path) -> None:
    assert problems(document.read_text(), document) == []


def test_readme_links_every_docs_page() -> None:
    readme = (ROOT / "README.md").read_text()
    index = (ROOT / "docs" / "README.md").read_text()
    for page in sorted((ROOT / "docs").glob("*.md")):
        if page.name != "README.md":
            assert f"({page.name})" in index, f"docs/README.md does not link {page.name}"
    assert "(docs/README.md)" in readme


@pytest.mark.parametrize("text, expected", [
    ("paper: [source](../shared/paper/000.txt)", "path outside the repository"),
    ("design notes in `../shared/design/`", "path outside the repository"),
    ("see /work/shared/design/physics.md", "absolute filesystem path"),
    ("output in `/tmp/run/bag`", "absolute filesystem path"),
    ("[notes](/home/someone/notes.md)", "absolute filesystem path"),
    ("[root](/README.md)", "absolute link"),
    ("kept in ~/pronk/bags", "home-relative path"),
    ("the [rosbag2 docs](https://github.com/ros2/rosbag2)", "URL outside the repository"),
    ("see www.example.org or file:///etc/hosts", "URL outside the repository"),
    ("[gone](docs/missing.md)", "link to a missing file"),
    ("[bad anchor](docs/README.md#no-such-heading)", "link to a missing heading"),
    ("[up](../../README.md)", "link outside the repository"),
])
def test_the_check_finds_what_points_outside(text: str, expected: str) -> None:
    found = problems(text, ROOT / "README.md")
    assert any(p.startswith(expected) for p in found), found


@pytest.mark.parametrize("text", [
    "topics /pronk/apex, /clock and /diagnostics; the service /pronk_player/pause",
    "[the index](docs/README.md), [a section](docs/README.md#pronk_ros-documentation)",
    "[self](#pronk_ros) and a code span `[not a link](nowhere.md)`",
    "```\n[not a link](nowhere.md)\n```",
    "the module pronk_ros/ros/run.py, bags/<name>/metadata.yaml, 1.6 m/s, 12000 N/m",
    "a Dask scheduler `--scheduler tcp://HOST:PORT`",
])
def test_the_check_accepts_what_stays_inside(text: str) -> None:
    assert problems(text, ROOT / "README.md") == []


def test_a_parent_path_that_stays_inside_is_accepted() -> None:
    assert problems("[the README](../README.md)", ROOT / "docs" / "README.md") == []


def test_heading_slugs_follow_github() -> None:
    assert slug("The approximate return map (V0, V1, V3)") == "the-approximate-return-map-v0-v1-v3"
    assert slug("Messages (`msgs_schema/msg/`, package `pronk_msgs`)") == (
        "messages-msgs_schemamsg-package-pronk_msgs")
    assert slug("`pronk bag analyze`: the offline re-check") == (
        "pronk-bag-analyze-the-offline-re-check")
    assert anchors("# A\n## A\n```\n# not a heading\n```\n") == {"a", "a-1"}


#: Package folders that docs name relative to pronk_ros/ (``core/slip.py``).
PACKAGES = tuple(sorted(p.name for p in (ROOT / "pronk_ros").iterdir() if p.is_dir()
                        and not p.name.startswith(("_", "."))))
#: Top-level folders that docs name from the repository root.
TOP_LEVEL = ("pronk_ros", "tests", "scripts", "msgs_schema", "docs")
_NAMED = re.compile(r"`((?:pronk_ros/)?[\w/]+\.py): (\w+)")


def code_paths(text: str) -> list[str]:
    """Repository paths named in code spans (``pronk_ros/ros/topics.py``, ``core/slip.py``);
    placeholders (``<name>``) and globs are left out."""
    found = []
    for match in _CODE.finditer(_FENCE.sub("", text)):
        for word in re.split(r"[\s,;()]+", match.group(2)):
            word = word.split(":")[0].rstrip(".")
            first = word.split("/")[0]
            if ("/" in word and re.fullmatch(r"[\w./-]+", word)
                    and (first in TOP_LEVEL or first in PACKAGES)):
                found.append(word)
    return found


def in_repository(path: str) -> Path:
    return ROOT / path if path.split("/")[0] in TOP_LEVEL else ROOT / "pronk_ros" / path


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_named_files_exist(document: Path) -> None:
    """A module the docs name in code exists (a move must update the docs)."""
    missing = [p for p in code_paths(document.read_text()) if not in_repository(p).exists()]
    assert missing == []


def missing_names(text: str) -> list[str]:
    """``module.py: name`` references whose module lacks a function, class or constant name."""
    missing = []
    for path, name in _NAMED.findall(text):
        source = in_repository(path)
        pattern = rf"^\s*(?:def|class)\s+{name}\b|^\s*{name}\s*[:=]"
        if not source.is_file() or not re.search(pattern, source.read_text(), re.MULTILINE):
            missing.append(f"{path}: {name}")
    return missing


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_named_functions_exist(document: Path) -> None:
    """``module.py: name`` in the docs names a function, class or constant of that module."""
    assert missing_names(document.read_text()) == []


def test_the_name_checks_can_fail() -> None:
    assert code_paths("`core/no_such_module.py` and `pronk_ros/ros/topics.py`") == [
        "core/no_such_module.py", "pronk_ros/ros/topics.py"]
    assert not in_repository("core/no_such_module.py").exists()
    assert in_repository("pronk_ros/ros/topics.py").exists()
    assert code_paths("`bags/<name>/metadata.yaml`, `m/s`, `N/m`") == []
    assert missing_names("`core/slip.py: simulate_stride` and `core/slip.py: no_such_name`, "
                         "`embedding.py: touchdown_leg_angle`") == [
        "core/slip.py: no_such_name", "embedding.py: touchdown_leg_angle"]

"""ros2 parameters YAML files (`--params-file`): node names, ``ros__parameters``, wildcards.

The layout is ros2's: each top-level key is a node name (``pronk_adapter`` or
``/pronk_adapter``) or a pattern (``/**`` every node, ``*`` one name token), holding a
``ros__parameters`` mapping whose nested mappings spell dotted names (``a: {b: 1}`` is
``a.b``). A key that names no launched node is refused with the list of those that are.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from pronk_ros.cli.node_names import absolute_name
from pronk_ros.core.errors import PronkError

PARAMETERS_KEY = "ros__parameters"

Overrides = dict[str, dict[str, object]]


def node_pattern(key: str) -> re.Pattern[str]:
    """The full node names a params-file key stands for (rcl's ``*`` and ``**`` wildcards)."""
    parts = re.split(r"(\*\*/?|\*)", absolute_name(key))
    spelled = {"**/": "(?:.*/)?", "**": ".*", "*": "[^/]*"}
    return re.compile("".join(spelled.get(part, re.escape(part)) for part in parts))


def flat_parameters(where: str, mapping: Mapping[object, object],
                    prefix: str = "") -> dict[str, object]:
    """``mapping`` with nested mappings as dotted names; PronkError for a non-finite number."""
    out: dict[str, object] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flat_parameters(where, value, f"{name}."))
            continue
        values = value if isinstance(value, list) else [value]
        if any(isinstance(v, float) and not math.isfinite(v) for v in values):
            raise PronkError(f"{where}: parameter {name}: the value must be finite")
        if value is None or any(isinstance(v, (list, Mapping)) for v in values):
            raise PronkError(f"{where}: parameter {name}: {value!r} is not a parameter value "
                             "(a scalar or a list of scalars)")
        out[name] = value
    return out


def load_params_file(path: Path, nodes: Sequence[str]) -> Overrides:
    """The parameter values ``path`` gives each of ``nodes`` (names without '/')."""
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PronkError(f"--params-file {path}: {exc.strerror or exc}") from None
    try:
        document = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        raise PronkError(f"--params-file {path}: not YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(document, dict):
        raise PronkError(f"--params-file {path}: not a mapping of node names to "
                         f"{PARAMETERS_KEY}")
    out: Overrides = {}
    for key, entry in document.items():
        where = f"--params-file {path}: {key}"
        if not isinstance(entry, dict) or not isinstance(entry.get(PARAMETERS_KEY), dict):
            raise PronkError(f"{where}: no {PARAMETERS_KEY} mapping under the node name")
        if extra := sorted(str(k) for k in entry if k != PARAMETERS_KEY):
            raise PronkError(f"{where}: unexpected key {', '.join(extra)} beside "
                             f"{PARAMETERS_KEY}")
        pattern = node_pattern(str(key))
        matched = [node for node in nodes if pattern.fullmatch(absolute_name(node))]
        if not matched:
            raise PronkError(f"{where}: no such node (the nodes are {', '.join(nodes)})")
        parameters = flat_parameters(where, entry[PARAMETERS_KEY])
        for node in matched:
            out.setdefault(node, {}).update(parameters)
    return out


def merged(*layers: Overrides) -> Overrides:
    """The layers' values per node, later layers winning."""
    out: Overrides = {}
    for layer in layers:
        for node, values in layer.items():
            out.setdefault(node, {}).update(values)
    return out

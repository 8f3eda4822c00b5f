"""The adapter node's law options reach the core settings (the lockstep runs are in
test_node_suite.py)."""

from __future__ import annotations

import pytest

from pronk_ros.core.errors import PronkError
from pronk_ros.core.stiffness_adapter import AdapterSettings
from pronk_ros.ros.adapter_node import adapter_settings


def test_the_paper_law_is_the_default_and_mit2_an_option() -> None:
    assert adapter_settings(AdapterSettings(), {}) == AdapterSettings()
    assert AdapterSettings().law == "mit"
    ours = adapter_settings(AdapterSettings(), {"law": "mit2", "max_step": 0.01,
                                                "bias_limit": 0.1, "band_low": 0.5})
    assert (ours.law, ours.max_step, ours.bias_limit, ours.band) == ("mit2", 0.01, 0.1,
                                                                     (0.5, 3.0))


def test_a_bad_law_is_refused() -> None:
    with pytest.raises(PronkError, match="law"):
        adapter_settings(AdapterSettings(), {"law": "mit3"})

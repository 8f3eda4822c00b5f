"""Contact by gait events: per-leg events for the Slimpod, the virtual leg's for the SLIP."""

from __future__ import annotations

import numpy as np

from pronk_ros.core.sampling import contact_at
from pronk_ros.core.states import GaitEvent


def test_slimpod_toes_stay_down_after_the_template_lifts_off() -> None:
    events = (GaitEvent("touchdown", 0.10), GaitEvent("touchdown", 0.11, 0),
              GaitEvent("touchdown", 0.12, 1), GaitEvent("bottom", 0.14),
              GaitEvent("liftoff", 0.17), GaitEvent("liftoff", 0.18, 0),
              GaitEvent("liftoff", 0.19, 1))
    times = np.array([0.105, 0.115, 0.175, 0.185, 0.195])
    contact = contact_at(events, 3, times)
    assert contact.tolist() == [[False, False, False], [True, False, False],
                                [True, True, False], [False, True, False],
                                [False, False, False]]


def test_the_virtual_leg_sets_every_column_without_per_leg_events() -> None:
    events = (GaitEvent("touchdown", 0.10), GaitEvent("bottom", 0.14),
              GaitEvent("liftoff", 0.17))
    contact = contact_at(events, 1, np.array([0.05, 0.10, 0.16, 0.17]))
    assert contact[:, 0].tolist() == [False, True, True, False]

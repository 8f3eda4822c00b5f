"""Closed-loop scenarios: plant, miscalibrated map, target, adaptation, and plant changes.

A scenario is what the in-process runner, the experiments and the ROS launcher all take; the
paper's experiments are YAML files in ``pronk_ros/scenarios/`` loaded by `load_scenario`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, Literal

import yaml

from pronk_ros.core.approximate_map import VARIANTS, ApproximateMap, Variant
from pronk_ros.core.deadbeat import (
    INPUT_SETS,
    INPUT_TORQUE_LAWS,
    TRACTION_RATIO,
    CommandBounds,
    InputSet,
    deadbeat_command,
)
from pronk_ros.core.embedding import EmbeddingSettings
from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.parameters import (
    LEGS_PER_PLANAR_LEG,
    Reading,
    SlimpodParams,
    SlipParams,
    nominal_slimpod,
)
from pronk_ros.core.slimpod import CONTACT_MODELS, SlimpodOptions
from pronk_ros.core.states import Apex, Command
from pronk_ros.core.stiffness_adapter import AdapterSettings

PlantKind = Literal["slimpod", "slip"]
PLANTS: tuple[str, ...] = ("slimpod", "slip")
CHANGEABLE: tuple[str, ...] = ("stiffness", "damping", "mass")


@dataclass(frozen=True)
class PlantChange:
    """A change of a plant parameter by ``fraction`` (e.g. -0.3), ramped linearly between the
    apexes ``start`` and ``end`` (a step when they are equal) and held afterwards."""

    parameter: str
    fraction: float
    start: int
    end: int

    def __post_init__(self) -> None:
        if self.parameter not in CHANGEABLE:
            raise InvalidParameterError(f"PlantChange.parameter must be one of {CHANGEABLE}, "
                                        f"got {self.parameter!r}")
        if not (math.isfinite(self.fraction) and self.fraction > -0.9):
            raise InvalidParameterError(f"PlantChange.fraction must be finite and > -0.9, "
                                        f"got {self.fraction!r}")
        if not 0 <= self.start <= self.end:
            raise InvalidParameterError(f"PlantChange needs 0 <= start <= end, "
                                        f"got {self.start}, {self.end}")

    def factor(self, stride: int) -> float:
        """Multiplier of the parameter during stride ``stride``."""
        if stride < self.start:
            return 1.0
        if stride >= self.end:
            return 1.0 + self.fraction
        return 1.0 + self.fraction * (stride - self.start) / (self.end - self.start)


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a closed-loop run (SI units, fractions as -0.2 for -20 %).

    The plant is the nominal robot of ``reading``; the map starts from the plant's template
    with the ``map_*_error`` miscalibrations and the output bias ``map_output_bias`` (a fraction
    of the target apex added to every prediction). ``input_set`` chooses the gait-level inputs
    the controller solves: "traction" (the default: SLIP-T, theta_td and a stance hip torque
    that follows the leg's radial force, tau(t) = tau_cmd F_r(t)/(m g), r_td = r_lo = l0,
    bounded by TRACTION_RATIO m g l0; the SLIP -> SLIP-T -> Slimpod chain, friction-feasible
    by design; physics.md D.1, D.4), "torque" (SLIP-T with a constant stance hip torque, which
    asks for tangential force at touchdown when the leg force is near zero: an ablation) or
    "radial" (the seed's literal theta_td, r_td with r_lo = l0; on the Slimpod the ablation,
    since its passive legs then touch down 9-15 degrees steeper than theta). Every node of a
    run reads the same scenario, so the default is the same for both plants (on the SLIP plant
    the traction inputs make it the SLIP-T template). ``contact`` is the Slimpod's contact
    model: "honest" (the default: unilateral legs, friction cones mu = 0.8, slip failures) or
    "bilateral" (the earlier sessions' legs, which may pull on the ground and never slip; the
    ablation, see docs/model.md). ``placement_pitch_bias`` [rad] is the Slimpod flight
    controller's `EmbeddingSettings.placement_pitch_bias` (0: every toe lands at the template
    touchdown; < 0 lands the front toe late, docs/results.md), ``traction_split_weight`` its
    stance controller's friction-aware allocation `EmbeddingSettings.traction_split_weight`
    (0, off, by default: measured worse, docs/results.md), ``stance_legs`` the Slimpod's
    `SlimpodParams.stance_legs` (default all three; the template stays the three legs' sum).
    """

    name: str = "default"
    description: str = ""
    plant: PlantKind = "slimpod"
    reading: Reading = "P6"
    target_height: float = 0.195
    target_speed: float = 1.6
    initial_height: float | None = None
    initial_speed: float | None = None
    strides: int = 60
    map_stiffness_error: float = 0.0
    map_damping_error: float = 0.0
    map_mass_error: float = 0.0
    map_output_bias: float = 0.0
    variant: Variant = "v3"
    input_set: InputSet = "traction"
    contact: str = "honest"
    adaptive: bool = True
    adapter: AdapterSettings = field(default_factory=AdapterSettings)
    plant_changes: tuple[PlantChange, ...] = ()
    placement_pitch_bias: float = 0.0
    traction_split_weight: float = 0.0
    stance_legs: tuple[bool, bool, bool] = (True, True, True)

    def __post_init__(self) -> None:
        if self.plant not in PLANTS:
            raise InvalidParameterError(f"Scenario.plant must be one of {PLANTS}, "
                                        f"got {self.plant!r}")
        if self.reading not in LEGS_PER_PLANAR_LEG:
            raise InvalidParameterError(f"Scenario.reading must be P6 or P3, "
                                        f"got {self.reading!r}")
        if self.variant not in VARIANTS:
            raise InvalidParameterError(f"Scenario.variant must be one of {sorted(VARIANTS)}, "
                                        f"got {self.variant!r}")
        if self.input_set not in INPUT_SETS:
            raise InvalidParameterError(f"Scenario.input_set must be one of {INPUT_SETS}, "
                                        f"got {self.input_set!r}")
        if self.contact not in CONTACT_MODELS:
            raise InvalidParameterError(f"Scenario.contact must be one of "
                                        f"{tuple(CONTACT_MODELS)}, got {self.contact!r}")
        if not 1 <= self.strides <= 100_000:
            raise InvalidParameterError(f"Scenario.strides must lie in [1, 100000], "
                                        f"got {self.strides!r}")
        for name in ("map_stiffness_error", "map_damping_error", "map_mass_error"):
            value = getattr(self, name)
            if not (math.isfinite(value) and -0.9 < value < 5.0):
                raise InvalidParameterError(f"Scenario.{name} must lie in (-0.9, 5), "
                                            f"got {value!r}")
        if not (math.isfinite(self.map_output_bias) and abs(self.map_output_bias) < 0.5):
            raise InvalidParameterError(f"Scenario.map_output_bias must lie in (-0.5, 0.5), "
                                        f"got {self.map_output_bias!r}")
        self.embedding_settings()  # validates the placement bias and the split weight
        self._nominal_slimpod  # noqa: B018  (validates the stance legs)
        self.target  # noqa: B018  (validates the target apex)
        self.initial  # noqa: B018

    @property
    def target(self) -> Apex:
        return Apex(self.target_height, self.target_speed)

    @property
    def initial(self) -> Apex:
        """Initial apex (the target unless given), at rest in pitch."""
        height = self.target_height if self.initial_height is None else self.initial_height
        speed = self.target_speed if self.initial_speed is None else self.initial_speed
        return Apex(height, speed)

    def slimpod_params(self, stride: int = 0) -> SlimpodParams:
        """The Slimpod plant during stride ``stride`` (plant changes applied)."""
        base = self._nominal_slimpod
        factors = {name: 1.0 for name in CHANGEABLE}
        for change in self.plant_changes:
            factors[change.parameter] *= change.factor(stride)
        return base.with_changes(leg_stiffness=base.leg_stiffness * factors["stiffness"],
                                 leg_damping=base.leg_damping * factors["damping"],
                                 mass=base.mass * factors["mass"],
                                 inertia=base.inertia * factors["mass"])

    def slimpod_options(self) -> SlimpodOptions:
        """The Slimpod's contact model, failure limits and integration step."""
        return CONTACT_MODELS[self.contact]

    def embedding_settings(self) -> EmbeddingSettings:
        """The Slimpod's flight and stance controllers (the default but for the placement
        bias and the traction split weight)."""
        return EmbeddingSettings(placement_pitch_bias=self.placement_pitch_bias,
                                 traction_split_weight=self.traction_split_weight)

    def plant_params(self, stride: int = 0) -> SlimpodParams | SlipParams:
        """The plant's true parameters during stride ``stride``."""
        slimpod = self.slimpod_params(stride)
        return slimpod if self.plant == "slimpod" else slimpod.template()

    @functools.cached_property
    def _nominal_slimpod(self) -> SlimpodParams:
        return nominal_slimpod(self.reading).with_changes(stance_legs=self.stance_legs)

    @functools.cached_property
    def _nominal_template(self) -> SlipParams:
        return self._nominal_slimpod.template()

    def map_params(self) -> SlipParams:
        """The map's initial (miscalibrated) model: the nominal template with the errors."""
        true = self._nominal_template
        return true.with_changes(stiffness=true.stiffness * (1.0 + self.map_stiffness_error),
                                 damping=true.damping * (1.0 + self.map_damping_error),
                                 mass=true.mass * (1.0 + self.map_mass_error))

    def approximate_map(self, stiffness: float | None = None,
                        output_bias: float | None = None) -> ApproximateMap:
        """The controller's map with the map stiffness k_hat [N/m] and the output bias
        beta_hat [fraction of X*] (defaults: the initial, miscalibrated ones); the one place a
        map is built from the scenario."""
        params = self.map_params()
        if stiffness is not None:
            params = params.with_changes(stiffness=stiffness)
        bias = self.map_output_bias if output_bias is None else output_bias
        return ApproximateMap(params, self.variant,
                              torque_law=INPUT_TORQUE_LAWS[self.input_set]).with_output_bias(
                                  bias, self.target)

    def command_bounds(self) -> CommandBounds:
        """Bounds of physics.md E for the scenario's leg and input set (radial or hip torque);
        the traction torque within +-TRACTION_RATIO m g l0 of the map's template."""
        params = self.map_params()
        if self.input_set == "traction":
            bound = TRACTION_RATIO * params.mass * params.gravity * params.rest_length
            return CommandBounds.for_leg(params.rest_length, torque=(-bound, bound),
                                         input_set=self.input_set)
        return CommandBounds.for_leg(params.rest_length, input_set=self.input_set)

    def fallback_command(self) -> Command:
        """What the plant runs before any controller answered: the dead-beat command from the
        initial apex to the target on the plant's true template (no miscalibration)."""
        true_map = ApproximateMap(self.slimpod_params().template(),
                                  torque_law=INPUT_TORQUE_LAWS[self.input_set])
        return deadbeat_command(self.initial, self.target, true_map,
                                bounds=self.command_bounds()).command

    def with_changes(self, **changes: Any) -> Scenario:
        return replace(self, **changes)


SCENARIO_DIR = resources.files("pronk_ros") / "scenarios"


def scenario_from_mapping(data: dict[str, Any]) -> Scenario:
    """A scenario from a YAML-style mapping; unknown keys are an error naming them."""
    known = {f.name for f in fields(Scenario)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InvalidParameterError(f"unknown scenario keys {unknown}; known: {sorted(known)}")
    values = dict(data)
    if "adapter" in values:
        adapter = values["adapter"] or {}
        if "band" in adapter:
            adapter = {**adapter, "band": tuple(adapter["band"])}
        values["adapter"] = AdapterSettings(**adapter)
    if "stance_legs" in values:
        values["stance_legs"] = tuple(values["stance_legs"] or ())
    if "plant_changes" in values:
        values["plant_changes"] = tuple(PlantChange(**c) for c in values["plant_changes"] or ())
    try:
        return Scenario(**values)
    except TypeError as exc:
        raise InvalidParameterError(f"invalid scenario: {exc}") from None


def scenario_names() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.name.removesuffix(".yaml") for p in SCENARIO_DIR.iterdir()
                  if p.name.endswith(".yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name, or a scenario YAML file by path."""
    path = Path(name_or_path)
    source: Path | Traversable
    if path.suffix in (".yaml", ".yml") and path.exists():
        source = path
    elif str(name_or_path) in scenario_names():
        source = SCENARIO_DIR / f"{name_or_path}.yaml"
    else:
        raise InvalidParameterError(f"no scenario {str(name_or_path)!r}: not a YAML file and "
                                    f"not one of {scenario_names()}")
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        reason = " ".join(str(exc).split())
        raise InvalidParameterError(f"scenario {str(name_or_path)!r} cannot be read: "
                                    f"{reason}") from None
    if not isinstance(data, dict):
        raise InvalidParameterError(f"scenario {str(name_or_path)!r} is not a YAML mapping")
    data.setdefault("name", path.stem if path.suffix else str(name_or_path))
    return scenario_from_mapping(data)


@dataclass(frozen=True)
class LimitedScenario(Scenario):
    """A scenario whose Slimpod has its own hip-torque limit or friction coefficient.

    ``torque_limit`` [N m per planar leg] replaces the robot's; ``friction`` (mu) the contact
    model's, which must have friction cones (the honest contact). None keeps either as it is.
    """

    torque_limit: float | None = None
    friction: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.friction is not None and CONTACT_MODELS[self.contact].friction is None:
            raise InvalidParameterError(f"a friction coefficient needs a contact with friction "
                                        f"cones, not {self.contact!r}")
        self.slimpod_params()  # validates the torque limit
        self.slimpod_options()  # and the friction coefficient

    def slimpod_params(self, stride: int = 0) -> SlimpodParams:
        params = super().slimpod_params(stride)
        return (params if self.torque_limit is None
                else params.with_changes(torque_limit=self.torque_limit))

    def slimpod_options(self) -> SlimpodOptions:
        options = super().slimpod_options()
        return options if self.friction is None else replace(options, friction=self.friction)

"""Once-per-stride adaptation of the map stiffness k_hat from the apex prediction error.

The prediction error e_n = X_{n+1} - X_hat_{n+1} (measured minus predicted apex, seed eq. (e))
drives either

* ``"mit"`` (default): the normalised sensitivity-gradient (MIT rule) update of physics.md F,
  k_{n+1} = k_n + gamma S^T W e / (eps + S^T W S), S = d f_hat / d k_hat at (X_n, u_n, k_n),
  W = diag(1/z*^2, 1/ydot*^2), stable for 0 < gamma < 2; or
* ``"literal"``: the seed's rule read as an inner product, k_{n+1} = k_n - K_e X_n^T e; or
* ``"mit2"`` (ours, beyond the paper; docs/two_parameter_adaptation.md): the same normalised
  gradient on two parameters, k_hat and the map's output bias beta_hat (a fraction of X* added
  to every prediction). In the scaled parameters p = (k_hat / k_ref, beta_hat) with
  S = d f_hat / d p (columns S_k k_ref and X*),
  p_{n+1} = p_n + gamma S^T W e / (eps + tr S^T W S), the step limited to ``max_step`` per
  stride in every scaled coordinate (its direction kept). With one parameter it is ``"mit"``;
  with two it can zero the 2-vector error the one-parameter law leaves orthogonal to S_k.

Every law projects k_hat onto a band around its reference value (and ``"mit2"`` beta_hat onto
|beta| <= ``bias_limit``); an error that cannot be trusted (a failed stride, NaN, an absurd
magnitude) is rejected with a reason and leaves the estimate unchanged. The other laws leave
beta_hat where it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from pronk_ros.core.errors import InvalidParameterError
from pronk_ros.core.states import Apex

AdaptationLaw = Literal["mit", "literal", "mit2"]
LAWS: tuple[str, ...] = ("mit", "literal", "mit2")
#: The map parameters an adapter may estimate, in the order of every sensitivity vector: the
#: stiffness k_hat [N/m] and the output bias beta_hat [fraction of X*] (``"mit2"`` only).
ADAPTED: tuple[str, ...] = ("stiffness", "output_bias")


@dataclass(frozen=True)
class AdapterSettings:
    """Tuning of the stiffness adapter.

    Attributes
    ----------
    law : {"mit", "literal"}
        Update rule (module docstring).
    gain : float
        MIT-rule gain gamma [-], 0 < gamma < 2 for a stable loop.
    literal_gain : float
        K_e of the literal rule [N/m per m^2]; physics.md F: 0 < K_e < 2 / |X*^T S|
        (about 4.4e4 at the nominal point), 1.1e4 matches gamma = 0.5 there.
    epsilon : float
        Regulariser of the MIT normalisation S^T W S [1/(N/m)^2].
    band : tuple of float
        Projection band of k_hat relative to the reference stiffness [-].
    max_relative_error : float
        Errors with |e_j| / X*_j above this are rejected as coming from a broken stride [-];
        a tighter gate would also reject the honest errors of a map that is 35 % off.
    max_step : float
        ``"mit2"``: largest step per stride of k_hat / k_ref and of beta_hat [-].
    bias_limit : float
        ``"mit2"``: beta_hat is projected onto [-bias_limit, bias_limit] [-].
    """

    law: AdaptationLaw = "mit"
    gain: float = 0.5
    literal_gain: float = 1.1e4
    epsilon: float = 1e-18
    band: tuple[float, float] = (0.3, 3.0)
    max_relative_error: float = 2.0
    max_step: float = 0.05
    bias_limit: float = 0.2

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise InvalidParameterError(f"AdapterSettings.law must be one of {LAWS}, "
                                        f"got {self.law!r}")
        for name in ("gain", "literal_gain", "epsilon", "max_relative_error", "max_step",
                     "bias_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidParameterError(f"AdapterSettings.{name} must be finite and >= 0, "
                                            f"got {value!r}")
        low, high = self.band
        if not (0.0 < low < 1.0 < high and math.isfinite(high)):
            raise InvalidParameterError(f"AdapterSettings.band must satisfy 0 < low < 1 < high, "
                                        f"got {self.band!r}")


@dataclass(frozen=True)
class PredictionSensitivity:
    """d X_hat_{n+1} / d p at (X_n, u_n, p_n), one entry per adapted parameter (`ADAPTED`).

    ``height`` [m per unit of p] and ``speed`` [(m/s) per unit of p]; for the stiffness per
    N/m, for the output bias per unit fraction (X* itself). A recording made before the output
    bias was adaptable carries the stiffness entry only (enough for the one-parameter laws).
    """

    height: tuple[float, ...]
    speed: tuple[float, ...]

    def __post_init__(self) -> None:
        if not (len(self.height) == len(self.speed) and 1 <= len(self.height) <= len(ADAPTED)):
            raise InvalidParameterError(f"a sensitivity needs one height and one speed entry "
                                        f"per adapted parameter {ADAPTED} (the first alone in "
                                        f"older recordings), got {len(self.height)} and "
                                        f"{len(self.speed)}")


@dataclass(frozen=True)
class StiffnessUpdate:
    """One adaptation step: the new estimate and what produced it (SI units).

    ``error_height``/``error_speed`` are NaN when no measured apex existed (a failed stride).
    ``output_bias``/``previous_output_bias`` are beta_hat after and before [fraction of X*],
    equal unless the law is ``"mit2"``.
    """

    stiffness: float
    previous_stiffness: float
    output_bias: float
    previous_output_bias: float
    error_height: float
    error_speed: float
    accepted: bool
    reason: str = ""


def updated_stiffness(stiffness: float, apex: Apex, predicted: Apex | None,
                      sensitivity: PredictionSensitivity | None, measured: Apex | None,
                      target: Apex, reference_stiffness: float,
                      settings: AdapterSettings = AdapterSettings(), *,
                      output_bias: float = 0.0) -> StiffnessUpdate:
    """The next map estimate k_hat_{n+1} (and beta_hat_{n+1}) from the prediction error of
    stride n.

    Parameters
    ----------
    stiffness : float
        k_hat_n, the map stiffness the command of stride n was solved with [N/m].
    apex : Apex
        Measured apex X_n the command answered.
    predicted : Apex or None
        The map's prediction X_hat_{n+1} for (X_n, u_n, k_hat_n); None when it predicted none.
    sensitivity : PredictionSensitivity or None
        d X_hat_{n+1} / d p at (X_n, u_n, p_n) (the MIT rule's S); None when the map gave
        none.
    measured : Apex or None
        Measured apex X_{n+1}; None when the stride failed.
    target : Apex
        Target apex X*, whose height [m] and speed [m/s] weight the error components.
    reference_stiffness : float
        Stiffness the projection band is relative to (the initial map value) [N/m].
    settings : AdapterSettings
        Law and gains.
    output_bias : float
        beta_hat_n, the map's output bias the command was solved with [fraction of X*].

    Returns
    -------
    StiffnessUpdate
        The new estimate, or the unchanged one with ``accepted=False`` and the reason.

    References
    ----------
    Er & Ankarali, "Adaptive control of underactuated planar pronking hexapod", MIT rule and
    update p_{n+1} = p_n - K_e X_n e; physics.md section F.
    """
    k, beta = stiffness, output_bias
    if measured is None:
        return StiffnessUpdate(k, k, beta, beta, math.nan, math.nan, False, "the stride failed")
    if predicted is None:
        return StiffnessUpdate(k, k, beta, beta, math.nan, math.nan, False,
                               "the map made no prediction")
    e_z = measured.height - predicted.height
    e_v = measured.speed - predicted.speed

    def rejected(reason: str) -> StiffnessUpdate:
        return StiffnessUpdate(k, k, beta, beta, e_z, e_v, False, reason)

    if not (math.isfinite(e_z) and math.isfinite(e_v)):
        return rejected("the prediction error is not finite")
    worst = max(abs(e_z) / target.height, abs(e_v) / abs(target.speed))
    if worst > settings.max_relative_error:
        return rejected(f"the prediction error ({worst:.0%} of the target) exceeds "
                        f"{settings.max_relative_error:.0%}")
    new_beta = beta
    if settings.law == "literal":
        step = -settings.literal_gain * (apex.height * e_z + apex.speed * e_v)
    elif sensitivity is None:
        return rejected("no sensitivity: the map predicts no completed stride at "
                        "k_hat +- its difference step")
    elif settings.law == "mit2":
        if len(sensitivity.height) < 2:
            return rejected("no output-bias sensitivity (a recording older than it)")
        step_k, step_beta = _two_parameter_step(sensitivity, e_z, e_v, target,
                                                reference_stiffness, settings)
        step = step_k * reference_stiffness
        new_beta = min(max(beta + step_beta, -settings.bias_limit), settings.bias_limit)
    else:
        s_z, s_v = sensitivity.height[0], sensitivity.speed[0]
        w_z, w_v = 1.0 / target.height**2, 1.0 / target.speed**2
        numerator = w_z * s_z * e_z + w_v * s_v * e_v
        denominator = settings.epsilon + w_z * s_z**2 + w_v * s_v**2
        step = settings.gain * numerator / denominator
    low, high = settings.band
    new_k = min(max(k + step, low * reference_stiffness), high * reference_stiffness)
    return StiffnessUpdate(new_k, k, new_beta, beta, e_z, e_v, True)


def _two_parameter_step(sensitivity: PredictionSensitivity, e_z: float, e_v: float,
                        target: Apex, reference_stiffness: float,
                        settings: AdapterSettings) -> tuple[float, float]:
    """The ``"mit2"`` step of (k_hat / k_ref, beta_hat): gamma S^T W e / (eps + tr S^T W S),
    scaled down (direction kept) until no coordinate moves more than ``max_step``."""
    columns = [(sensitivity.height[j] * scale / target.height,
                sensitivity.speed[j] * scale / target.speed)
               for j, scale in enumerate((reference_stiffness, 1.0))]
    e_zw, e_vw = e_z / target.height, e_v / target.speed
    denominator = settings.epsilon + sum(c_z**2 + c_v**2 for c_z, c_v in columns)
    steps = [settings.gain * (c_z * e_zw + c_v * e_vw) / denominator for c_z, c_v in columns]
    largest = max(abs(s) for s in steps)
    if largest > settings.max_step:
        steps = [s * settings.max_step / largest for s in steps]
    return steps[0], steps[1]

"""[controller]: the kinds, each kind's defaults (the paper's gains written once), gains, safeguards."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uuvtransport.config.fields import (
    _f,
)

# The gains and additions each adaptive kind defaults to; a scenario's explicit key overrides its kind's.
# `paper` is the paper's law and Sec. 5 gains with nothing added (Λ = 10 I on its L-scaled ϕ, S = I);
# `paper_tuned` is the law retuned for the simulated vehicle, with the σ-modification on eq. 49, the
# orientation term on eq. 47 and roll compensation of τ̄ on the actuators (README, "Controller"), adapting
# ϕ in the paper's L-scaled coordinates (since the physics of issue 13); its gains were retuned when the
# hull drag came from the geometry (issue 21; docs/tuning.md, "The hull drag from the geometry").
# The ablations and the baseline (which reads none of these) take `paper_tuned`'s.
CONTROLLER_KIND_DEFAULTS: dict[str, dict[str, Any]] = {
    "paper": {
        "k_a": 5.0,
        "k_v": 1.0,
        "k_m": 0.5,
        "k_c": 1.0,
        "k_o": 0.0,
        "adapt_gain": 10.0,
        "adapt_coordinates": "paper",
        "adapt_leak": 0.0,
        "adapt_deadzone": 0.0,
        "nn_gain": 1.0,
        "roll_compensation": 0.0,
    },
    "paper_tuned": {
        "k_a": 50.0,
        "k_v": 2.0,
        "k_m": 0.18,
        "k_c": 0.3,
        "k_o": 0.4,
        "adapt_gain": 10.0,
        "adapt_coordinates": "paper",
        "adapt_leak": 0.3,
        "adapt_deadzone": 0.0,
        "nn_gain": 1.0,
        "roll_compensation": 1.0,
    },
}


for _kind in ("paper_tuned_no_nn", "paper_tuned_no_adapt", "baseline"):
    CONTROLLER_KIND_DEFAULTS[_kind] = CONTROLLER_KIND_DEFAULTS["paper_tuned"]


CONTROLLER_KINDS = ("paper", "paper_tuned", "baseline", "paper_tuned_no_nn", "paper_tuned_no_adapt")


# kinds that were renamed: a file naming one gets an error that names the new one
CONTROLLER_KINDS_RENAMED = {"paper_no_nn": "paper_tuned_no_nn", "paper_no_adapt": "paper_tuned_no_adapt"}


class _KindFloat(float):
    """A gain the controller table took from its kind's defaults (a plain float everywhere else).

    The mark lets `dataclasses.replace(c, kind=...)` give the new kind's defaults for the gains the
    scenario left out, while the gains it set (plain floats) stay.
    """

    __slots__ = ()


class _KindStr(str):
    """A choice taken from the kind's defaults (see `_KindFloat`)."""

    __slots__ = ()


def controller_additions(c: ControllerConfig) -> list[str]:
    """What a controller table adds to, or changes in, the paper's law and gains (eq. 46-50, Sec. 5).

    Empty for `kind = "paper"` with its defaults; ["baseline PD"] for the baseline. Each entry names the
    key and its value against the paper's (`"k_a 50 (paper 5)"`, `"sigma-modification adapt_leak 0.3"`).
    """
    if c.kind == "baseline":
        return ["baseline PD (not the paper's law)"]
    paper = CONTROLLER_KIND_DEFAULTS["paper"]
    out: list[str] = []
    if c.kind.endswith("_no_nn"):
        out.append("no NN term (eq. 50 off)")
    if c.kind.endswith("_no_adapt"):
        out.append("no adaptation (eq. 49 off)")
    for key in ("k_a", "k_v", "k_m", "k_c", "adapt_gain", "nn_gain"):
        if getattr(c, key) != paper[key]:
            out.append(f"{key} {getattr(c, key):g} (paper {paper[key]:g})")
    if c.adapt_coordinates != paper["adapt_coordinates"]:
        out.append(f"adapt_coordinates {c.adapt_coordinates} (paper: the L-scaled phi)")
    if c.adapt_leak > 0.0:
        out.append(f"sigma-modification adapt_leak {c.adapt_leak:g} on eq. 49")
    if c.k_o > 0.0:
        out.append(f"orientation term k_o {c.k_o:g} on eq. 47")
    if c.adapt_deadzone > 0.0:
        out.append(f"adaptation dead zone adapt_deadzone {c.adapt_deadzone:g}")
    if c.roll_compensation > 0.0:
        out.append(f"roll compensation roll_compensation {c.roll_compensation:g} on the actuators' axes")
    return out


def _by_kind(key: str) -> str:
    return ", ".join(f"{k}: {CONTROLLER_KIND_DEFAULTS[k][key]:g}" for k in ("paper", "paper_tuned"))


@dataclass(frozen=True)
class ControllerConfig:
    """Formation controller selection and gains (method.md §3, §4; paper Sec. 5).

    `kind = "paper"` is the paper's law with its Sec. 5 gains and nothing added; `paper_tuned` is the
    law retuned for the simulated vehicle, with a σ-modification on eq. 49, an orientation term on
    eq. 47 and roll compensation of τ̄ (README, "Controller"); `paper_tuned_no_nn` and
    `paper_tuned_no_adapt` are `paper_tuned` without eq. 50 or eq. 49. A gain left out takes its
    kind's default (each key's meaning gives paper's and paper_tuned's; the ablations and the
    baseline take paper_tuned's); a key the scenario gives overrides it, and
    `dataclasses.replace(c, kind=...)` gives the new kind's defaults for the keys the scenario left
    out. The safeguards (`freeze_when_saturated`, `pitch_guard`, `cos_floor`) are the same for every
    kind; the paper has no
    actuator limits, so it has none of them.
    """

    kind: str = _f(
        "baseline",
        "",
        "'paper' (the paper's law and gains), 'paper_tuned', 'baseline' (PD), 'paper_tuned_no_nn', "
        "'paper_tuned_no_adapt'. The old 'paper_no_nn' and 'paper_no_adapt' are errors naming these.",
        choices=CONTROLLER_KINDS,
    )
    k_a: float = _f(None, "N·s/m", f"k_a of eq. 46 ({_by_kind('k_a')}).", lo=0.0, hi=1e4)
    k_v: float = _f(None, "", f"k_v of eq. 47 ({_by_kind('k_v')}).", lo=0.0, hi=1e4)
    k_m: float = _f(None, "", f"k_m of eq. 48 ({_by_kind('k_m')}).", lo=0.0, hi=1e4)
    k_c: float = _f(
        None,
        "s/m",
        f"k_c of eq. 50 ({_by_kind('k_c')}); it caps the NN's steady output near ‖ψ‖²/k_c "
        "(README, Controller).",
        lo=0.0,
        hi=1e4,
    )
    k_o: float = _f(
        None,
        "1/s",
        f"Orientation keeping, a trivial-motion addition to eq. 47 ({_by_kind('k_o')}); README, Controller.",
        lo=0.0,
        hi=100.0,
    )
    adapt_gain: float = _f(
        None, "", f"Λ = this × I (eq. 49) in `adapt_coordinates` ({_by_kind('adapt_gain')}).", lo=0.0, hi=1e6
    )
    adapt_coordinates: str = _f(
        None,
        "",
        "The ϕ that Λ acts on: 'paper' (the paper's L-scaled ϕ = (m, I1/L², I2/L², D̄11, D̄12/L, ...), "
        "method.md §1) or 'unscaled' (ϕ in SI units: Λ 16× the paper's on six entries, 4× on four). "
        "paper: paper, paper_tuned: paper (unscaled until the added mass and physical cables).",
        choices=("paper", "unscaled"),
    )
    adapt_leak: float = _f(
        None, "1/s", f"σ-modification -σ ϕ̂ added to eq. 49 ({_by_kind('adapt_leak')}).", lo=0.0, hi=100.0
    )
    adapt_deadzone: float = _f(
        None,
        "m/s",
        "ϕ̂ is held (eq. 49 and its σ term off) while the vehicle's |ṽ| is below this "
        f"({_by_kind('adapt_deadzone')}).",
        lo=0.0,
        hi=10.0,
    )
    nn_gain: float = _f(
        None,
        "",
        f"S⁻¹ = this × I, the NN learning rate (eq. 50) ({_by_kind('nn_gain')}).",
        lo=0.0,
        lo_open=True,
        hi=1e6,
    )
    roll_compensation: float = _f(
        None,
        "",
        "The share of each vehicle's measured roll by which τ̄'s pitch and yaw torques are turned onto "
        "the body's actuators, an addition: the paper's model has no roll, and on a rolled hull the body's "
        "-y and z axes are not the model's pitch and yaw axes (method.md §3) "
        f"({_by_kind('roll_compensation')}).",
        lo=0.0,
        hi=1.0,
    )
    freeze_when_saturated: bool = _f(
        True, "", "Safeguard: a vehicle whose command was clipped or pitch-guarded does not adapt that tick."
    )
    pitch_guard: bool = _f(
        True,
        "",
        "Safeguard: past vehicle.max_pitch_deg the pitch torque pitches the vehicle back at least as "
        "hard as a restoring PD (method.md §3).",
    )
    cos_floor: float | None = _f(
        None,
        "",
        "Safeguard: floor on |cos θ| inside J (eq. 5); default cos(vehicle.max_pitch_deg).",
        lo=0.0,
        lo_open=True,
        hi=1.0,
    )
    baseline_kp: float = _f(8.0, "N/m", "Baseline PD proportional gain.", lo=0.0, hi=1e4)
    baseline_kd: float = _f(12.0, "N·s/m", "Baseline PD derivative gain.", lo=0.0, hi=1e4)

    def __post_init__(self) -> None:
        # a gain left out takes its kind's default (a kind not in the table fails in the loader's check)
        # (also one it took from another kind: `dataclasses.replace(c, kind=...)` passes those on)
        defaults = CONTROLLER_KIND_DEFAULTS.get(self.kind, CONTROLLER_KIND_DEFAULTS["paper_tuned"])
        for key, value in defaults.items():
            if getattr(self, key) is None or isinstance(getattr(self, key), _KindFloat | _KindStr):
                object.__setattr__(
                    self, key, _KindStr(value) if isinstance(value, str) else _KindFloat(value)
                )

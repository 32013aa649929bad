"""Every parameter of the plant and of the controller, declared once.

Each :class:`Parameter` carries its name, default, unit, allowed range, description, the
paper's symbol, the component it belongs to and the FMU that exposes it. The FMU variables,
the command-line options and the README's parameter table are generated from
:data:`PARAMETERS`; nothing else lists them again.

Standard library only: this module is shipped inside the FMUs.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from .errors import ParameterError

Value = float | int | bool

PLANT = "plant"
CONTROLLER = "controller"

#: Components, in the order the docs list them.
COMPONENTS = ("plant", "disturbance", "controller", "network", "switch", "limits",
              "formulation")

#: Integer codes of the controller formulation and their names.
FORMULATIONS = {1: "paper", 2: "corrected"}


@dataclass(frozen=True)
class Parameter:
    """One declared parameter.

    ``kind`` is the FMI type (``Real``, ``Integer`` or ``Boolean``); ``minimum`` and
    ``maximum`` are inclusive, as FMI's min/max are. ``tunable`` marks parameters whose
    change during a run is meaningful and honoured from the next communication point.
    ``choices`` names the values of an enumeration-like Integer (``formulation``).
    """

    name: str
    default: Value
    description: str
    component: str
    fmu: str
    kind: str = "Real"
    unit: str = ""
    minimum: float | None = None
    maximum: float | None = None
    symbol: str = ""
    tunable: bool = False
    choices: Mapping[int, str] = field(default_factory=dict)

    def range_text(self) -> str:
        """The allowed range as it appears in error messages and docs."""
        if self.kind == "Boolean":
            return "{false, true}"
        if self.choices:
            return "{" + ", ".join(f"{k} ({v})" for k, v in self.choices.items()) + "}"
        return f"[{_number(self.minimum)}, {_number(self.maximum)}]"

    def check(self, value: object) -> Value:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        if self.kind == "Boolean":
            if isinstance(value, bool):
                return value
            if isinstance(value, (int, float)) and value in (0, 1):
                return bool(value)
            raise ParameterError(self.name, value, self.range_text())
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(self.name, value, self.range_text())
        if self.kind == "Integer":
            if isinstance(value, float) and not value.is_integer():
                raise ParameterError(self.name, value, self.range_text())
            value = int(value)
            if self.choices and value not in self.choices:
                raise ParameterError(self.name, value, self.range_text())
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(self.name, value, self.range_text())
        if (self.minimum is not None and value < self.minimum) or (
            self.maximum is not None and value > self.maximum
        ):
            raise ParameterError(self.name, value, self.range_text())
        return value


def _number(value: float | None) -> str:
    return "-inf" if value is None else f"{value:g}"


def _real(name: str, default: float, minimum: float, maximum: float, description: str, *,
          component: str, fmu: str, unit: str = "", symbol: str = "",
          tunable: bool = False) -> Parameter:
    return Parameter(name, default, description, component, fmu, "Real", unit, minimum,
                     maximum, symbol, tunable)


def _gain(name: str, default: float, description: str, symbol: str, *, minimum: float = 0.0,
          maximum: float = 1e6, unit: str = "", component: str = "controller") -> Parameter:
    """A tunable constant of the controller."""
    return _real(name, default, minimum, maximum, description, component=component,
                 fmu=CONTROLLER, unit=unit, symbol=symbol, tunable=True)


def _switch(name: str, description: str, default: bool = True) -> Parameter:
    return Parameter(name, default, description, "switch", CONTROLLER, "Boolean", tunable=True)


PARAMETERS: tuple[Parameter, ...] = (
    # Plant, Eq. (1) with (58)-(61).
    _real("B", 2.0, 1.0, 100.0, "Input gain of the plant (58); the paper requires B >= 1",
          component="plant", fmu=PLANT, symbol="B"),
    _real("x1_start", 2.0, -100.0, 100.0, "Initial value of x1", component="plant", fmu=PLANT,
          symbol="x1(0)"),
    _real("x2_start", 0.1, -100.0, 100.0, "Initial value of x2", component="plant", fmu=PLANT,
          symbol="x2(0)"),
    _real("zeta_start", 1.0, -100.0, 100.0, "Initial value of the unmodeled dynamics (60)",
          component="plant", fmu=PLANT, symbol="ζ(0)"),
    _real("plant_step_max", 1e-3, 1e-6, 1.0,
          "Largest internal RK4 step of the plant; a longer communication step is subdivided",
          component="plant", fmu=PLANT, unit="s"),
    # Disturbances, Table 2.
    Parameter("disturbance_case", 1,
              "Disturbance case: 1, 2, 3 = the paper's Table 2; 0 = custom, taken from the "
              "amplitude and frequency parameters", "disturbance", PLANT, "Integer",
              minimum=0, maximum=3, choices={0: "custom", 1: "case 1", 2: "case 2",
                                             3: "case 3"}),
    _real("d1_amplitude", 0.1, 0.0, 100.0,
          "Amplitude of the mismatched disturbance d1 = A sin(w t) (case 0 only)",
          component="disturbance", fmu=PLANT, symbol="d1", tunable=True),
    _real("d1_frequency", 0.1, 0.0, 1000.0, "Angular frequency of d1 (case 0 only)",
          component="disturbance", fmu=PLANT, unit="rad/s", tunable=True),
    _real("d2_amplitude", 0.2, 0.0, 100.0,
          "Amplitude of the matched disturbance d2 = A sin(w t) (case 0 only)",
          component="disturbance", fmu=PLANT, symbol="d2", tunable=True),
    _real("d2_frequency", 0.2, 0.0, 1000.0, "Angular frequency of d2 (case 0 only)",
          component="disturbance", fmu=PLANT, unit="rad/s", tunable=True),
    _real("df_amplitude", 0.1, 0.0, 100.0,
          "Amplitude of the model uncertainty Δf = A sin(0.2 x1 + 0.1 x2) (case 0 only)",
          component="disturbance", fmu=PLANT, symbol="Δf", tunable=True),
    # Controller gains and constants, Eqs. (16), (17), (20), (31)-(33), (51).
    _gain("k0", 10.0, "Gain on the integral s0 in the virtual control (16)", "k0"),
    _gain("k1", 4.0, "Gain on s1 in the virtual control (16)", "k1"),
    _gain("k2", 10.0, "Gain on s2 (z2) in the nominal control (31)", "k2"),
    _gain("observer_gain", 10.0, "Gain of the disturbance observer (17)", "L", unit="1/s"),
    _gain("B_nominal", 2.0, "The controller's value of the known input gain B", "B",
          minimum=1.0, maximum=100.0),
    _gain("alpha", 0.1, "Width of tanh(s2/α) in the robust term of (31) and law (33)", "α",
          minimum=1e-6, maximum=1e3),
    _gain("eps_u", 2.0, "Smoothing constant of the actual control (32)", "ε_u", minimum=1e-9),
    _gain("eps_rho", 0.1, "Width of tanh(s2/ε_ρ) in φ_ρ (51)", "ε_ρ", minimum=1e-6,
          maximum=1e3),
    _gain("gamma_r", 100.0, "Weight Γ_r of the dynamic signal in φ_ρ (51)", "Γ_r",
          minimum=1e-6, maximum=1e9),
    _gain("gamma0", 3.0, "Decay rate of the dynamic signal r (20), (62)", "γ0", unit="1/s",
          maximum=1e3),
    _gain("lambda_eps", 0.3, "Leakage of the adaptive law for ε̂_v (33)", "λ_ε", maximum=1e3),
    _gain("lambda_theta", 0.1, "Leakage of the adaptive law for Θ̂ (33)", "λ_Θ", maximum=1e3),
    _gain("lambda_vartheta", 0.2, "Leakage of the adaptive law for ϑ̂ (33)", "λ_ϑ",
          maximum=1e3),
    _gain("gamma_theta", 10.0, "Adaptation gain Γ_Θ of the network weights (33)", "Γ_Θ"),
    _gain("gamma_vartheta", 1.2, "Adaptation gain Γ_ϑ of ϑ̂ (33)", "Γ_ϑ"),
    _real("vartheta_start", 3.0, 0.0, 1e3, "Initial value of ϑ̂", component="controller",
          fmu=CONTROLLER, symbol="ϑ̂(0)"),
    _real("r_start", 0.5, 0.0, 1e3, "Initial value of the dynamic signal r (62)",
          component="controller", fmu=CONTROLLER, symbol="r(0)"),
    _gain("saturation_margin", 0.05,
          "Corrected formulation: x2c is clipped to the band of x2 shrunk by this fraction of "
          "its width on each side", "m", maximum=0.49),
    _gain("filter_tau", 0.02,
          "Corrected formulation: time constant of the command filter x2f", "τ", minimum=1e-6,
          maximum=10.0, unit="s"),
    _real("controller_step_max", 1e-3, 1e-6, 1.0,
          "Largest internal Euler step of the controller states; a longer communication step "
          "is subdivided", component="controller", fmu=CONTROLLER, unit="s"),
    # BIAS-RBFNN, Eqs. (8)-(9).
    _gain("rbf_width", 2.0, "Width σ of the Gaussian activations (8)", "σ", minimum=1e-3,
          maximum=100.0, component="network"),
    _gain("rbf_bias", 0.1, "Bias b added to every activation (9)", "b", minimum=-10.0,
          maximum=10.0, component="network"),
    # Switches for the paper's comparisons (Figs. 2-3).
    _switch("use_rbfnn", "Use the BIAS-RBFNN term Θ̂ᵀΦ in (31) and adapt Θ̂"),
    _switch("use_robust_input", "Use the actual-control law (32); off means u = u_c"),
    _switch("use_observer", "Use the disturbance observer (17); off means d̂1 = 0"),
    _switch("use_phi_rho", "Use the dynamic-signal term φ_ρ (51) in (31)"),
    _switch("use_conditional_integration",
            "Hold s0 while x2c is clipped (corrected formulation) and s1 pushes it further "
            "out, and while u is at a limit"),
    # Output limits of u (an industrial controller block's; not in the paper).
    _switch("use_u_limits", "Clip u to [u_min, u_max] (not in the paper: a band may then be "
            "left)", default=False),
    _gain("u_min", -100.0, "Lower limit of u (with use_u_limits); below u_max", "u_min",
          minimum=-1e6, maximum=1e6, component="limits"),
    _gain("u_max", 100.0, "Upper limit of u (with use_u_limits); above u_min", "u_max",
          minimum=-1e6, maximum=1e6, component="limits"),
    # Formulation.
    Parameter("formulation", 2,
              "Controller formulation: 1 = the paper as written, 2 = corrected (stage 2 tracks "
              "the filtered virtual control)", "formulation", CONTROLLER, "Integer",
              minimum=1, maximum=2, choices=FORMULATIONS),
)

BY_NAME: dict[str, Parameter] = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class Signal:
    """An input or output of one FMU (always Real): the FMU variable and the core attribute."""

    name: str
    fmu: str
    causality: str
    description: str
    unit: str = ""


SIGNALS: tuple[Signal, ...] = (
    Signal("u", PLANT, "input", "Control input u of the plant (1)"),
    Signal("x1", PLANT, "output", "State x1 of the plant (1)"),
    Signal("x2", PLANT, "output", "State x2 of the plant (1)"),
    Signal("zeta", PLANT, "output", "Unmodeled dynamics ζ (60)"),
    Signal("x1", CONTROLLER, "input", "Measured state x1"),
    Signal("x2", CONTROLLER, "input", "Measured state x2"),
    Signal("u", CONTROLLER, "output",
           "Actual control u (32), or u_c with the robust law off; clipped with use_u_limits"),
    Signal("x_d", CONTROLLER, "output", "Desired signal x_d (63)"),
    Signal("b1_lower", CONTROLLER, "output", "Lower bound of x1 (63)"),
    Signal("b1_upper", CONTROLLER, "output", "Upper bound of x1 (63)"),
    Signal("b2_lower", CONTROLLER, "output", "Lower bound of x2 (63)"),
    Signal("b2_upper", CONTROLLER, "output", "Upper bound of x2 (63)"),
    Signal("s1", CONTROLLER, "output", "Transformed state s1 (12)"),
    Signal("s2", CONTROLLER, "output",
           "Transformed state of stage 2: s2 (12) in the paper formulation, z2 in the corrected"),
    Signal("x2c", CONTROLLER, "output", "Virtual control x2c (16), before any clipping"),
    Signal("s0", CONTROLLER, "output", "Integral s0 = ∫ s1 dt of the virtual control (16)"),
    Signal("d1_hat", CONTROLLER, "output", "Disturbance observer estimate d̂1 (17)"),
    Signal("r", CONTROLLER, "output", "Dynamic signal r (62)"),
    Signal("epsv_hat", CONTROLLER, "output", "Adaptive parameter ε̂_v (33)"),
    Signal("vartheta_hat", CONTROLLER, "output", "Adaptive parameter ϑ̂ (33)"),
    Signal("theta_hat_norm", CONTROLLER, "output", "Euclidean norm of the 81 weights Θ̂ (33)"),
    Signal("u_c", CONTROLLER, "output", "Nominal control u_c (31)"),
)


def input_start(signal: Signal) -> float:
    """Start value of an input: the plant's start value of the signal if it has one, else 0
    (the controller's x1, x2 start at the plant's x(0))."""
    parameter = BY_NAME.get(f"{signal.name}_start")
    return float(parameter.default) if parameter is not None else 0.0


def signals(fmu: str, causality: str) -> tuple[Signal, ...]:
    """The inputs or outputs of one FMU, in order."""
    return tuple(s for s in SIGNALS if s.fmu == fmu and s.causality == causality)


def for_fmu(fmu: str) -> tuple[Parameter, ...]:
    """The parameters exposed by one FMU (``"plant"`` or ``"controller"``), in order."""
    return tuple(p for p in PARAMETERS if p.fmu == fmu)


def defaults(fmu: str) -> dict[str, Value]:
    """Default values of one FMU's parameters."""
    return {p.name: p.default for p in for_fmu(fmu)}


def resolve(fmu: str, values: Mapping[str, object] | None = None) -> dict[str, Value]:
    """Defaults of ``fmu`` overridden by ``values``, every value checked against its range.

    Raises ParameterError for an unknown name, a value outside its range, or values that
    contradict each other (u_max not above u_min).
    """
    known = {p.name: p for p in for_fmu(fmu)}
    resolved = {name: p.default for name, p in known.items()}
    for name, value in (values or {}).items():
        if name not in known:
            raise ParameterError(name, value, f"a parameter of the {fmu} "
                                 f"({', '.join(sorted(known))})", unknown=True)
        resolved[name] = known[name].check(value)
    if fmu == CONTROLLER and not resolved["u_min"] < resolved["u_max"]:
        upper = _number(BY_NAME["u_max"].maximum)
        raise ParameterError("u_max", resolved["u_max"],
                             f"(u_min = {resolved['u_min']:g}, {upper}]")
    return resolved


def retuned(fmu: str, values: Mapping[str, Value], name: str, value: object,
            ) -> dict[str, Value]:
    """``values`` with ``name`` changed during a run: checked, and refused for a fixed one."""
    resolved = resolve(fmu, {**values, name: value})
    if not BY_NAME[name].tunable and resolved[name] != values[name]:
        raise ParameterError(name, resolved[name], f"{values[name]!r} (fixed during a run)")
    return resolved


def closest(name: str, names: Iterable[str]) -> str:
    """ "; did you mean k0?" for the known names closest to ``name`` (a name differing only in
    case comes first), or ""."""
    names = list(names)
    by_lower = {known.lower(): known for known in names}
    same = [by_lower[name.lower()]] if name.lower() in by_lower else []
    near = difflib.get_close_matches(name.lower(), list(by_lower), n=3)
    matches = list(dict.fromkeys([*same, *(by_lower[match] for match in near)]))
    return f"; did you mean {', '.join(matches)}?" if matches else ""


def formulation_code(name_or_code: object) -> int:
    """The Integer code of a formulation given as ``paper``/``corrected`` or 1/2."""
    for code, name in FORMULATIONS.items():
        if name_or_code in (code, name, str(code)):
            return code
    raise ParameterError("formulation", name_or_code, BY_NAME["formulation"].range_text())


def markdown_table(parameters: Iterable[Parameter] = PARAMETERS) -> str:
    """The README's parameter table, generated from the declarations."""
    rows = ["| FMU | name | symbol | type | default | unit | range | tunable | description |",
            "|---|---|---|---|---|---|---|---|---|"]
    for p in parameters:
        default = str(p.default).lower() if p.kind == "Boolean" else f"{p.default:g}"
        rows.append(f"| {p.fmu} | `{p.name}` | {p.symbol} | {p.kind} | {default} | {p.unit} | "
                    f"{p.range_text()} | {'yes' if p.tunable else 'no'} | {p.description} |")
    return "\n".join(rows)

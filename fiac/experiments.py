"""The recorded experiments behind the README's tables, and the README's generated sections.

``python -m fiac.experiments`` reruns them (in-process, sampled loop at 1 ms, 20 s) and
rewrites the sections of README.md between ``<!-- BEGIN name -->`` and ``<!-- END name -->``:

* ``cases``: what ``fiac cases`` prints, and its figure of x1 (needs the FMUs built);
* ``masters``: the fiac master, fmpy's SSP master, libcosim and ecos side by side (needs the FMUs);
* ``rbf``: the choice of the network's width σ and bias b, which the paper does not give;
* ``windup``: case 3 over 80 s with the conditional integration of s0 on and off;
* ``limits``: case 3 with and without output limits on u, and its figures;
* ``convergence``: the sampled loop against the continuous reference;
* ``notes``: cases 1-3 × {corrected, paper} × {full, no network, no robust law};
* ``parameters``: the parameter table, generated from :mod:`fiac.core.parameters`;
* ``signals``: the FMU inputs and outputs, generated likewise.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np

from fiac.analysis import summary, tracking_error
from fiac.core.parameters import FORMULATIONS, PARAMETERS, SIGNALS, markdown_table
from fiac.simulate import simulate_sampled

README = Path(__file__).resolve().parent.parent / "README.md"

#: The ablations of the notes table: label -> controller settings.
ABLATIONS: dict[str, dict[str, object]] = {
    "full": {},
    "no network": {"use_rbfnn": False},
    "no robust law": {"use_robust_input": False},
}


def _margin(row: Mapping[str, object], state: str) -> str:
    """Min margin to a band, or the time the band was left."""
    if row["status"] == "violation":
        return f"left at {row['violation_time']:.2f} s"
    return f"{row[f'margin_{state}']:.3f}"


def _number(value: object, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.{digits}g}"


def rbf_table(cases: Iterable[int] = (1, 2, 3)) -> str:
    """σ ∈ {1, 2} × b ∈ {0, 0.1, 0.5}: tracking of the corrected law, band exit of the paper's."""
    lines = ["| σ | b | case | corrected: max \\|x1 - x_d\\| on [5, 20] s | corrected: min margin "
             "x2 | paper: band left at |",
             "|---|---|---|---|---|---|"]
    for width in (1.0, 2.0):
        for bias in (0.0, 0.1, 0.5):
            for case in cases:
                network = {"rbf_width": width, "rbf_bias": bias}
                corrected = summary(simulate_sampled({"disturbance_case": case}, network))
                paper = summary(simulate_sampled({"disturbance_case": case},
                                                 {**network, "formulation": 1}))
                left = (f"{paper['violation_time']:.2f} s" if paper["status"] == "violation"
                        else "held")
                lines.append(f"| {width:g} | {bias:g} | {case} | "
                             f"{_number(corrected['tracking_error'])} | "
                             f"{_margin(corrected, 'x2')} | {left} |")
    return "\n".join(lines)


def notes_table(cases: Iterable[int] = (1, 2, 3)) -> str:
    """The README's table of the two formulations and their ablations in cases 1-3."""
    lines = ["| case | formulation | controller | min margin x1 | min margin x2 | "
             "max \\|x1 - x_d\\| on [5, 20] s | max \\|u\\| | sign changes of u |",
             "|---|---|---|---|---|---|---|---|"]
    for case in cases:
        for code in (2, 1):
            for label, settings in ABLATIONS.items():
                row = summary(simulate_sampled({"disturbance_case": case},
                                               {**settings, "formulation": code}))
                lines.append(f"| {case} | {FORMULATIONS[code]} | {label} | {_margin(row, 'x1')} | "
                             f"{_margin(row, 'x2')} | {_number(row['tracking_error'])} | "
                             f"{_number(row['max_abs_u'])} | {row['u_sign_changes']} |")
    return "\n".join(lines)


def windup_table(stop_time: float = 80.0) -> str:
    """Case 3 over ``stop_time``: conditional integration of s0 on and off."""
    windows = ((10.0, 20.0), (30.0, 40.0), (60.0, 70.0))
    lines = ["| conditional integration | max \\|s0\\| | min margin x1 | "
             + " | ".join(f"max \\|x1 - x_d\\| on [{a:g}, {b:g}] s" for a, b in windows) + " |",
             "|---|---|---|" + "---|" * len(windows)]
    for on in (True, False):
        result = simulate_sampled({"disturbance_case": 3},
                                  {"use_conditional_integration": on}, stop_time=stop_time)
        row = summary(result)
        errors = " | ".join(_number(tracking_error(result.data, window)) for window in windows)
        lines.append(f"| {'on (default)' if on else 'off'} | "
                     f"{_number(float(np.max(np.abs(result.data['s0']))))} | "
                     f"{_margin(row, 'x1')} | {errors} |")
    return "\n".join(lines)


#: The limits |u| <= U of the limits experiment (None: none, as in the paper).
U_LIMITS = (None, 20.0, 5.0, 1.5)


def limits_section(case: int = 3) -> str:
    """Case ``case`` with u unlimited and limited to |u| <= U: a table and two figures
    (docs/limits_x2.png, docs/limits_u.png)."""
    from fiac.plots import control_figure, state_figure

    lines = ["| limit | status | min margin x1 | min margin x2 | max \\|x1 - x_d\\| on [5, 20] s | "
             "max \\|u\\| | time at the limit | max \\|s0\\| |",
             "|---|---|---|---|---|---|---|---|"]
    runs = {}
    for limit in U_LIMITS:
        settings = {} if limit is None else {"use_u_limits": True, "u_min": -limit,
                                             "u_max": limit}
        label = "none (paper)" if limit is None else f"\\|u\\| <= {limit:g}"
        result = simulate_sampled({"disturbance_case": case}, settings)
        runs["no limit" if limit is None else f"|u| <= {limit:g}"] = result
        row = summary(result)
        u = result.data["u"]
        at_limit = 0.0 if limit is None else float(np.mean(np.abs(u) >= limit))
        where = (f"{result.violation.state} left its {result.violation.edge} band at "
                 f"{result.violation.time:.2f} s" if result.violation else row["status"])
        lines.append(f"| {label} | {where} | {_margin(row, 'x1')} | {_margin(row, 'x2')} | "
                     f"{_number(row['tracking_error'])} | {_number(row['max_abs_u'])} | "
                     f"{at_limit:.1%} | {_number(float(np.max(np.abs(result.data['s0']))))} |")
    docs = README.parent / "docs"
    state_figure(runs, "x2", docs / "limits_x2.png",
                 f"x2 in case {case} with and without limits on u")
    control_figure(runs, docs / "limits_u.png", f"u in case {case} with and without limits")
    return "\n".join(lines) + ("\n\n![x2 of case 3 under the limits](docs/limits_x2.png)\n\n"
                               "![u of case 3 under the limits](docs/limits_u.png)")


def _distance(data: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """max and RMS over time of |(x1, x2) - reference| (same time grid)."""
    error = np.hypot(data["x1"] - reference["x1"], data["x2"] - reference["x2"])
    return float(np.max(error)), float(np.sqrt(np.mean(error**2)))


def convergence_table(cases: Iterable[int] = (1, 3)) -> str:
    """The sampled loop against the continuous reference at 4, 2 and 1 ms, and the error of
    the controller's Euler steps (one per 1 ms step against 100 substeps)."""
    from fiac.simulate import simulate_continuous

    steps = (4e-3, 2e-3, 1e-3)
    references = {case: simulate_continuous({"disturbance_case": case}).data for case in cases}
    lines = ["| step | " + " | ".join(f"case {c} max | case {c} RMS" for c in cases) + " |",
             "|---|" + "---|---|" * len(references)]
    for step in steps:
        cells = []
        for case, reference in references.items():
            sampled = simulate_sampled({"disturbance_case": case}, step_size=step).data
            cells += [_number(v) for v in _distance(sampled, reference[:: round(step / 1e-3)])]
        lines.append(f"| {step * 1e3:g} ms | " + " | ".join(cells) + " |")
    case = next(iter(references))
    one = simulate_sampled({"disturbance_case": case}).data
    many = simulate_sampled({"disturbance_case": case}, {"controller_step_max": 1e-5}).data
    lines += ["", f"Case {case} at 1 ms, max / RMS: one Euler step per communication step "
              f"against 100 substeps: {_pair(_distance(one, many))}; one step against the "
              f"reference: {_pair(_distance(one, references[case]))}; 100 substeps against the "
              f"reference: {_pair(_distance(many, references[case]))}."]
    return "\n".join(lines)


def _pair(values: tuple[float, float]) -> str:
    return " / ".join(_number(v) for v in values)


def signals_table() -> str:
    """The FMU inputs and outputs, from the declarations."""
    lines = ["| FMU | name | causality | description |", "|---|---|---|---|"]
    lines += [f"| {s.fmu} | `{s.name}` | {s.causality} | {s.description} |" for s in SIGNALS]
    return "\n".join(lines)


def cases_section() -> str:
    """The output of ``fiac cases`` (the fmpy co-simulation) and its figure of x1."""
    import contextlib
    import io
    import shutil
    import tempfile

    from fiac.cli import main as cli

    with tempfile.TemporaryDirectory() as folder:
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            code = cli(["cases", "--output-dir", folder])
        if code:
            raise RuntimeError("fiac cases failed")
        docs = README.parent / "docs"
        docs.mkdir(exist_ok=True)
        for written, shown in (("x1_cases.png", "cases_x1.png"), ("u_cases.png", "cases_u.png")):
            shutil.copyfile(Path(folder) / written, docs / shown)
    table = "\n".join(line for line in printed.getvalue().splitlines()
                      if not line.startswith("figures:"))
    return (f"```\n$ fiac cases\n{table}\n```\n\n"
            "![x1 with its band and x_d in cases 1-3, |e1| and the distance to the band]"
            "(docs/cases_x1.png)\n\n"
            "![u in cases 1-3: the robust law's chattering in case 3](docs/cases_u.png)")


def masters_section() -> str:
    """The masters side by side (:func:`fiac.masters.masters_table`; needs the FMUs)."""
    from fiac.masters import masters_table

    return masters_table()


SECTIONS: dict[str, Callable[[], str]] = {
    "cases": cases_section,
    "masters": masters_section,
    "parameters": lambda: markdown_table(PARAMETERS),
    "signals": signals_table,
    "rbf": rbf_table,
    "windup": windup_table,
    "limits": limits_section,
    "convergence": convergence_table,
    "notes": notes_table,
}


def replace_section(text: str, name: str, content: str) -> str:
    """``text`` with the section ``name`` replaced by ``content``."""
    pattern = re.compile(rf"(<!-- BEGIN {name} -->\n)(?:.*?\n)?(<!-- END {name} -->)",
                         re.DOTALL)
    if not pattern.search(text):
        raise KeyError(f"README has no section {name!r}")
    return pattern.sub(lambda m: m.group(1) + content.rstrip("\n") + "\n" + m.group(2), text)


def main(argv: list[str] | None = None) -> int:
    """Regenerate README sections (all, or those named)."""
    parser = argparse.ArgumentParser(prog="python -m fiac.experiments", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", choices=[*SECTIONS, []], default=[],
                        help="sections to regenerate (default: all)")
    parser.add_argument("--print", action="store_true", help="print instead of updating README")
    args = parser.parse_args(argv)
    names = args.sections or list(SECTIONS)
    if args.print:
        for name in names:
            print(f"## {name}\n{SECTIONS[name]()}\n")
        return 0
    text = README.read_text(encoding="utf-8")
    for name in names:
        text = replace_section(text, name, SECTIONS[name]())
    README.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The ``fiac`` command line: simulate, cases, compare, crosscheck, host-env.

Every subcommand has ``--help``; the exit code is 0 on success and 1 on an error, which is
reported as one line on stderr (no traceback). Parameters of either FMU are set by name with
``--set NAME=VALUE``; the names, types and ranges come from :mod:`fiac.core.parameters`.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from fiac.analysis import summary
from fiac.console import (
    PROGRESS_DELAY,
    CommandError,
    format_table,
    parameters_from,
    positive_seconds,
    progress_bar,
    say,
)
from fiac.core.errors import FiacError
from fiac.core.parameters import BY_NAME, FORMULATIONS
from fiac.simulate import SimulationResult

#: The comparison of the paper's Figs. 2-3 as controller settings.
COMPARISONS: dict[str, dict[str, object]] = {
    "FIAC (corrected)": {"formulation": 2},
    "without BIAS-RBFNN": {"formulation": 2, "use_rbfnn": False},
    "without robust law (32)": {"formulation": 2, "use_robust_input": False},
    "FIAC as written (paper)": {"formulation": 1},
}


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line and exit code 1."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(1, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# -- running --------------------------------------------------------------------------------

def run_engine(engine: Callable[..., SimulationResult], parameters: Mapping[str, object],
               args: argparse.Namespace, description: str) -> SimulationResult:
    """One run with a progress bar."""
    with progress_bar(description, args.quiet) as update:
        return engine(parameters, stop_time=args.stop_time, step_size=args.step_size,
                      progress=update)


def make_engine(args: argparse.Namespace) -> Callable[..., SimulationResult]:
    """The engine for --engine, with the FMUs of --models."""
    from fiac.engines import engine

    return engine(args.engine, args.models)


def close_engine(engine: object) -> None:
    close = getattr(engine, "close", None)
    if close is not None:
        close()


# -- subcommands ----------------------------------------------------------------------------

def command_simulate(args: argparse.Namespace) -> int:
    """One run; CSV and figure on request; exit 1 if the run stopped early."""
    from fmpy.util import write_csv

    parameters = parameters_from(args)
    engine = make_engine(args)
    try:
        result = run_engine(engine, parameters, args, "simulate")
    finally:
        close_engine(engine)
    if args.output:
        write_csv(args.output, result.data)
        say(args, f"wrote {args.output} ({len(result.data)} rows)")
    if args.plot:
        from fiac.plots import run_figure

        run_figure(result, Path(args.plot), _title(parameters))
        say(args, f"wrote {args.plot}")
    if len(result.data):
        say(args, format_table({_title(parameters): summary(result)}, "run"))
    if not result.ok:
        raise CommandError(f"the run stopped early: {result.message}")
    return 0


def _title(parameters: Mapping[str, object]) -> str:
    case = parameters.get("disturbance_case", BY_NAME["disturbance_case"].default)
    formulation = FORMULATIONS[int(parameters.get("formulation", 2))]
    return f"case {case}, {formulation}"


def command_cases(args: argparse.Namespace) -> int:
    """The main job: cases 1-3 as a co-simulation, a table and the figures of Figs. 4-7."""
    from fiac.plots import control_figure, signals_figure, state_figure

    base = parameters_from(args)
    engine = make_engine(args)
    results: dict[str, SimulationResult] = {}
    try:
        for case in (1, 2, 3):
            results[f"case {case}"] = run_engine(engine, {**base, "disturbance_case": case},
                                                 args, f"case {case}")
    finally:
        close_engine(engine)
    rows = {label: summary(result) for label, result in results.items()}
    formulation = FORMULATIONS[int(base.get("formulation", 2))]
    say(args, f"FIAC ({formulation} formulation), {args.engine} engine, "
              f"{args.stop_time:g} s at a step of {args.step_size:g} s")
    say(args, format_table(rows, "case"))
    out = Path(args.output_dir)
    written = [
        state_figure(results, "x1", out / "x1_cases.png", f"x1 in cases 1-3 ({formulation})"),
        state_figure(results, "x2", out / "x2_cases.png", f"x2 in cases 1-3 ({formulation})"),
        control_figure(results, out / "u_cases.png", f"u in cases 1-3 ({formulation})"),
        signals_figure(results, ("epsv_hat", "vartheta_hat", "theta_hat_norm"),
                       out / "adaptive_parameters.png", "Adaptive parameters"),
        signals_figure(results, ("r", "zeta"), out / "r_zeta.png",
                       "Dynamic signal r and unmodeled dynamics zeta"),
    ]
    say(args, "figures: " + ", ".join(str(path) for path in written))
    return 0


def command_compare(args: argparse.Namespace) -> int:
    """The paper's Figs. 2-3 comparison as parameter settings."""
    from fiac.plots import control_figure, state_figure

    base = parameters_from(args)
    base.setdefault("disturbance_case", 1)
    engine = make_engine(args)
    results: dict[str, SimulationResult] = {}
    try:
        for label, settings in COMPARISONS.items():
            results[label] = run_engine(engine, {**base, **settings}, args, label)
    finally:
        close_engine(engine)
    say(args, f"Comparison (Figs. 2-3), case {base['disturbance_case']}, {args.engine} engine")
    say(args, format_table({label: summary(r) for label, r in results.items()}, "controller"))
    out = Path(args.output_dir)
    case = base["disturbance_case"]
    written = [state_figure(results, state, out / f"compare_{state}.png",
                            f"{state} under the compared controllers, case {case}")
               for state in ("x1", "x2")]
    written.append(control_figure(results, out / "compare_u.png",
                                  f"u of the compared controllers, case {case}"))
    say(args, "figures: " + ", ".join(str(path) for path in written))
    return 0


def command_crosscheck(args: argparse.Namespace) -> int:
    """FMI cross-check artefacts for both FMUs, each validated with fmpy."""
    from fiac.crosscheck import write_crosscheck

    reports = write_crosscheck(Path(args.directory), stop_time=args.stop_time,
                               step_size=args.step_size, models=args.models)
    failed = False
    for report in reports:
        say(args, f"{report.model}: {report.directory}")
        for problem in report.problems:
            failed = True
            print(f"  problem: {problem}", file=sys.stderr)
        if not report.problems:
            say(args, "  artefacts valid; fmpy's run agrees with the reference")
    if failed:
        raise CommandError("cross-check validation failed (see the problems above)")
    return 0


def command_host_env(args: argparse.Namespace) -> int:
    """Print the environment a C host needs to load the FMUs."""
    from fiac.hostenv import format_environment, host_environment

    print(format_environment(host_environment()))
    return 0


# -- parser ---------------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fiac`` and its subcommands."""
    from fiac.engines import ENGINE_NAMES

    parser = _Parser(prog="fiac", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)

    quiet = _Parser(add_help=False)
    quiet.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    run = _Parser(add_help=False)
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="set any FMU parameter of the plant or the controller (repeatable)")
    run.add_argument("--formulation", choices=list(FORMULATIONS.values()),
                     help="controller formulation (default: corrected)")
    run.add_argument("--stop-time", type=positive_seconds, default=20.0,
                     help="seconds (default 20)")
    run.add_argument("--step-size", type=positive_seconds, default=1e-3,
                     help="communication step in seconds (default 1e-3)")
    run.add_argument("--engine", choices=ENGINE_NAMES, default="fiac",
                     help="co-simulation master (default: fiac, the fmpy master)")
    run.add_argument("--models", type=Path, metavar="DIR",
                     help="folder with FIACPlant.fmu and FIACController.fmu (default: models/)")

    simulate = sub.add_parser("simulate", parents=[quiet, run], help="one run",
                              description=command_simulate.__doc__)
    simulate.add_argument("--case", type=int, choices=(0, 1, 2, 3),
                          help="disturbance case: 1-3 = Table 2, 0 = custom amplitudes")
    simulate.add_argument("--output", metavar="CSV", help="write the result as CSV")
    simulate.add_argument("--plot", metavar="PNG", help="draw x1, x2 and u")
    simulate.set_defaults(handler=command_simulate)

    cases = sub.add_parser("cases", parents=[quiet, run], help="cases 1-3: table and figures",
                           description=command_cases.__doc__)
    cases.add_argument("--output-dir", default="results", help="figures folder (results)")
    cases.set_defaults(handler=command_cases)

    compare = sub.add_parser("compare", parents=[quiet, run],
                             help="the paper's Figs. 2-3 comparison",
                             description=command_compare.__doc__)
    compare.add_argument("--case", type=int, choices=(0, 1, 2, 3),
                         help="disturbance case (default 1)")
    compare.add_argument("--output-dir", default="results", help="figures folder (results)")
    compare.set_defaults(handler=command_compare)

    cross = sub.add_parser("crosscheck", parents=[quiet], help="FMI cross-check artefacts",
                           description=command_crosscheck.__doc__)
    cross.add_argument("directory", nargs="?", default="crosscheck", metavar="DIR",
                       help="output folder (default crosscheck)")
    cross.add_argument("--stop-time", type=positive_seconds, default=20.0,
                       help="seconds (default 20)")
    cross.add_argument("--step-size", type=positive_seconds, default=1e-2,
                       help="step of the reference runs (default 1e-2: keeps each CSV under "
                            "the cross-check's 1 MB)")
    cross.add_argument("--models", type=Path, metavar="DIR",
                       help="folder with FIACPlant.fmu and FIACController.fmu (default: models/)")
    cross.set_defaults(handler=command_crosscheck)

    host = sub.add_parser("host-env", parents=[quiet],
                          help="environment for C hosts (LD_PRELOAD, PYTHONHOME, PYTHONPATH)",
                          description=command_host_env.__doc__)
    host.set_defaults(handler=command_host_env)

    from fiac.sweep import add_parser as add_sweep_parser

    add_sweep_parser(sub, quiet, run)
    return parser


def _version() -> str:
    import fiac

    return f"fiac {fiac.__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fiac`` command."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version, or a usage error (one line, code 1)
        return int(stop.code or 0)
    started = time.perf_counter()
    try:
        code = args.handler(args)
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return 1
    except (CommandError, FiacError, ValueError, ArithmeticError, OSError, RuntimeError) as error:
        text = " ".join(str(error).split()) or type(error).__name__
        print(f"{parser.prog} {args.command}: error: {text}", file=sys.stderr)
        return 1
    if not getattr(args, "quiet", False) and time.perf_counter() - started > PROGRESS_DELAY:
        print(f"done in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    return code


if __name__ == "__main__":
    raise SystemExit(main())

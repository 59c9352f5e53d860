"""drake-el: the command line. The only module that prints for the user and
chooses exit codes.

Exit codes: 0 success; 1 (check) a sufficient condition fails; 2 bad input;
3 a run stopped early: Zeno detection, divergence, a stalled integrator, a
failing trigger law or an error Drake reports (results kept, marked
incomplete); 4 an internal error (a bug: please
report it); 130 interrupted.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from drake_el.command_folders import guarded
from drake_el.interrupts import interrupted, load_libraries, sigterm_as_ctrl_c
from drake_el.scenario_types import StopKind

EXIT_OK, EXIT_CONDITION, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_INTERNAL = 0, 1, 2, 3, 4
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        raise UsageError(f"{self.prog}: {message}")


def positive_time(text: str) -> float:
    """An argparse type: a finite number > 0 (also for the examples' flags)."""
    from drake_el import number_check
    from drake_el.errors import ScenarioError

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    try:
        return number_check.positive("time", value)
    except ScenarioError:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}") from None


MAX_DEPTH_RANGE = (0, 100)  # Graphviz nesting; the diagram is 3 levels deep


def _max_depth(text: str) -> int:
    lo, hi = MAX_DEPTH_RANGE
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"must be an integer from {lo} to {hi}, got {value}")
    return value


def _output_dir(text: str) -> Path:
    if not text:  # Path("") is the current folder: refuse rather than write there
        raise argparse.ArgumentTypeError("expected a folder path, got an empty string")
    return Path(text)


def job_count(text: str) -> int:
    """An argparse type: an integer >= 1 (also for the examples' --jobs)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def version_text() -> str:
    """drake_el's version and Drake's, as ``drake-el --version`` prints them:
    from the installed packages' metadata (pydrake imported only where the
    metadata lacks Drake, as in a build from source)."""
    from importlib import metadata

    from drake_el import __version__

    try:
        drake = metadata.version("drake")
    except metadata.PackageNotFoundError:
        try:
            import pydrake

            drake = pydrake.__version__
        except ImportError:
            drake = "not installed"
    return f"drake-el {__version__} (drake {drake})"


class _VersionAction(argparse.Action):
    """--version: prints :func:`version_text` and exits 0 (computed only
    when asked for)."""

    def __init__(
        self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None
    ):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit()


DESCRIPTION = """\
The event-triggered leader-following consensus of Euler-Lagrange arms
(high-order disturbance observer, eq. (5); distributed sliding-mode control
with an event trigger, eqs. (7)-(11)) as a Drake block diagram.

Every command takes the scenario the same way: a YAML file as its first
argument, or nothing for the letter's scenario (examples/letter.yaml spells
out its values). `drake-el COMMAND -h` says what each command writes."""

EPILOG = """\
exit codes: 0 success; 1 a sufficient condition fails (check); 2 bad input
(one line on stderr, nothing written); 3 a run stopped early or a case
failed (results kept, marked incomplete); 4 internal error; 130 interrupted."""


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="drake-el",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--version", action=_VersionAction, help="print drake_el's and Drake's versions and exit"
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    def command(name, summary, details):
        """A subcommand whose one-line help (the list of commands) and
        description (its own -h) say what it does and what it writes."""
        return sub.add_parser(
            name,
            help=summary,
            description=f"{summary[0].upper()}{summary[1:]}. {details}",
            epilog=EPILOG,
        )

    def scenario_arg(sp):
        sp.add_argument(
            "scenario",
            nargs="?",
            default=None,
            metavar="SCENARIO.yaml",
            help="the scenario file (default: the letter's scenario)",
        )

    def output_arg(sp):
        sp.add_argument(
            "--output",
            required=True,
            type=_output_dir,
            metavar="DIR",
            help="the results folder (created if missing)",
        )

    def t_final_arg(sp):
        sp.add_argument(
            "--t-final",
            type=positive_time,
            default=None,
            metavar="T",
            help="the simulated time in seconds (default: the scenario's t_final)",
        )

    def scheduler_arg(sp):
        sp.add_argument(
            "--scheduler",
            default=None,
            metavar="ADDRESS",
            help="run on the Dask cluster of this scheduler (e.g. tcp://host:8786); "
            "default: a local cluster of worker processes",
        )

    def batch_args(sp, what="runs"):
        """--jobs and --scheduler of the commands that run batches on Dask."""
        from drake_el.runner import MAX_JOBS_PER_CORE

        sp.add_argument(
            "--jobs",
            type=job_count,
            default=None,
            help=f"worker processes of the local cluster (default: one per {what[:-1]} up to "
            f"2 x cores, else one per core; at most {MAX_JOBS_PER_CORE} x cores, never more "
            f"than the {what}); with --scheduler, the most {what} in flight",
        )
        scheduler_arg(sp)

    sp = command(
        "simulate",
        "simulate one scenario",
        "Writes DIR/summary.json, trajectories.npz, events.csv, the figures "
        "observer.png, tracking.png and triggers.png, replay.html (a Meshcat animation "
        "in one file) and diagram.dot (and diagram.svg where Graphviz is installed).",
    )
    scenario_arg(sp)
    output_arg(sp)
    t_final_arg(sp)
    sp.add_argument("--no-figures", action="store_true", help="write no PNG figures")

    sp = command(
        "reproduce",
        "reproduce the letter's simulation with HODO orders 1, 2 and 3",
        "Runs the scenario (default: the letter's) with observer orders 1, 2 and 3 on "
        "Dask and writes DIR/report.md (each claim of the letter beside what the runs "
        "measured), Figs. 3-5 (observer.png, tracking.png, triggers.png), summary.json, "
        "diagram.dot and a run folder per order (DIR/order1, order2, order3).",
    )
    group = sp.add_mutually_exclusive_group()
    scenario_arg(group)
    group.add_argument(
        "--scenario",
        dest="scenario_alias",
        default=None,
        metavar="SCENARIO.yaml",
        help="the same as the SCENARIO.yaml argument (an alias; give one of the two)",
    )
    output_arg(sp)
    t_final_arg(sp)
    batch_args(sp)

    sp = command(
        "diagram",
        "export the scenario's block diagram as Graphviz",
        "Writes DIR/diagram.dot (and diagram.svg where Graphviz's dot is installed); "
        "runs no simulation.",
    )
    scenario_arg(sp)
    output_arg(sp)
    sp.add_argument(
        "--max-depth",
        type=_max_depth,
        default=1,
        metavar="D",
        help=f"the Graphviz nesting depth, {MAX_DEPTH_RANGE[0]}..{MAX_DEPTH_RANGE[1]} (default 1)",
    )

    sp = command(
        "check",
        "check the letter's conditions for a scenario",
        "Prints the verdicts on Assumption 1, Lemma 1, Property 2 and Theorems 1-3 "
        "(writes no file); exit code 1 when a sufficient condition fails.",
    )
    scenario_arg(sp)
    sp.add_argument("--json", action="store_true", help="print the report as JSON")

    sp = command(
        "study",
        "run a parameter grid or Monte Carlo study on Dask",
        "Writes DIR/runs.csv, runs.parquet, study.md, study.json, tradeoff.png (a grid) "
        "or distributions.png (random draws) and cases/<id>/summary.json; the same "
        "command on the same folder resumes an interrupted study.",
    )
    sp.add_argument(
        "study",
        metavar="STUDY.yaml",
        help="the study file: base scenario, grid and random draws (docs/studies.md)",
    )
    output_arg(sp)
    t_final_arg(sp)
    batch_args(sp, "cases")

    sp = command(
        "compare",
        "compare the trigger variants on one scenario",
        "Runs the scenario with each trigger variant (the letter's trigger as written, "
        "time regularization, a boundary layer, periodic checks, a constant threshold, "
        "continuous control, dynamic triggering) on Dask and writes DIR/compare.md, "
        "compare.png, summary.json and a run folder per variant (DIR/variants/<name>).",
    )
    scenario_arg(sp)
    output_arg(sp)
    t_final_arg(sp)
    batch_args(sp)

    sp = sub.add_parser(
        "replay",
        help="rebuild the Meshcat replay of a run folder",
        description="Rebuild the Meshcat replay of a run folder that `drake-el simulate` "
        "wrote (summary.json, trajectories.npz). Writes RUN_DIR/replay.html (or --output "
        "FILE), one HTML file that loads nothing from the network; --meshcat serves it on "
        "127.0.0.1 until Ctrl-C (exit code 130).",
        epilog=EPILOG,
    )
    sp.add_argument("run_dir", type=_output_dir, help="the run folder")
    sp.add_argument(
        "--output",
        type=_output_dir,
        default=None,
        help="the HTML file to write (default: RUN_DIR/replay.html; with --meshcat: none)",
    )
    sp.add_argument(
        "--meshcat",
        action="store_true",
        help="serve the replay on a Meshcat at 127.0.0.1, print its URL, run until Ctrl-C",
    )
    return p


def _progress_bar(total: float, desc: str):
    """A tqdm bar over simulated time, or None when stderr is not a terminal."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(
        total=total, desc=desc, unit="s(sim)", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s"
    )


def _warn_checks(checks: dict) -> None:
    from drake_el.theory import failed_conditions

    for line in failed_conditions(checks):
        print(f"warning: {line}", file=sys.stderr)


def _note_long_run(scenario, t_final: float, runs: int = 1, workers: int = 1) -> None:
    """One line on stderr before runs expected to take more than
    resources.LONG_RUN_S of wall time (the benchmark's measured cost per
    follower and simulated second)."""
    from drake_el.resources import LONG_RUN_S, wall_time_estimate

    seconds = wall_time_estimate(scenario, t_final) * runs / max(1, workers)
    if seconds > LONG_RUN_S:
        print(
            f"drake-el: this may take about {seconds / 60:.0f} min or more "
            f"({scenario.num_followers} followers, {t_final:g} s simulated"
            + (f", {runs} runs" if runs > 1 else "")
            + ", by the benchmark's cost per follower and simulated second)",
            file=sys.stderr,
        )


def _note_slow_checks(scenario) -> None:
    """One line on stderr before a theory report that searches Property 2's
    constants (arms of four links or more: seconds to tens of seconds per
    distinct nominal arm), so that the wait is explained."""
    n = scenario.num_joints
    if n >= 4:
        from drake_el.arms import params_key

        distinct = {params_key(f.nominal) for f in scenario.followers}
        print(
            f"drake-el: Property 2 by search for {len(distinct)} distinct {n}-link nominal "
            "arm(s) (no closed form); this takes a while",
            file=sys.stderr,
        )


# The folders the guarded commands write, each as its own module lays it
# out (imported when the command runs: the parser needs no pydrake).
def _run_layout():
    from drake_el.results import RUN_LAYOUT

    return RUN_LAYOUT


def _reproduce_layout():
    from drake_el.reproduce import folder_layout

    return folder_layout((1, 2, 3))


def _compare_layout():
    from drake_el.compare import folder_layout

    return folder_layout()


@guarded(_run_layout)
def cmd_simulate(args) -> int:
    from drake_el.files import lock_folder
    from drake_el.results import mark_started, metrics, write_run
    from drake_el.scenario import load_scenario
    from drake_el.simulate import run
    from drake_el.theory import add_run_measurements, theory_report

    scenario = load_scenario(args.scenario)
    t_final = args.t_final or scenario.t_final
    from drake_el.resources import check_memory

    check_memory(scenario, t_final)  # before the theory report and any file
    _note_slow_checks(scenario)
    _note_long_run(scenario, t_final)
    checks = theory_report(scenario)
    _warn_checks(checks)
    lock_folder(args.output)
    mark_started(args.output, "simulate")
    bar = _progress_bar(t_final, "simulate")

    def progress(t):
        if bar is not None:
            bar.update(t - bar.n)

    built = []  # the diagram run() simulates: diagram.dot draws that one
    try:
        result = run(scenario, t_final=t_final, progress=progress, on_built=built.append)
    finally:
        if bar is not None:
            bar.close()
    m = metrics(result)
    checks = add_run_measurements(
        checks,
        m["min_inter_event_time"],
        m["events_per_follower"],
        result.t_reached,
        (result.stop_kind, result.reason),
    )
    data = write_run(
        args.output,
        result,
        checks,
        figures=not args.no_figures,
        diagram=built[0].diagram,
        extra={"t_requested": t_final},
    )
    for line in data.get("replay") or []:
        if "segments" in line:  # a model file drawn without its own geometry
            print(f"drake-el: {line}", file=sys.stderr)
    if result.complete:
        print(f"simulated {t_final:g} s in {result.wall_time_s:.1f} s; results in {args.output}")
        return EXIT_OK
    print(f"stopped: {result.reason}; partial results in {args.output}", file=sys.stderr)
    return EXIT_INTERRUPTED if result.stop_kind is StopKind.INTERRUPTED else EXIT_STOPPED


@guarded(_reproduce_layout)
def cmd_reproduce(args) -> int:
    from drake_el.reproduce import reproduce
    from drake_el.scenario import load_scenario

    # SCENARIO.yaml or its alias --scenario (the parser refuses both at once)
    base = load_scenario(args.scenario if args.scenario is not None else args.scenario_alias)
    t_final = args.t_final or base.t_final
    bars = {}

    def progress(order, t):
        if not sys.stderr.isatty():
            return
        if order not in bars:
            from tqdm import tqdm

            bars[order] = tqdm(
                total=t_final,
                desc=f"order {order}",
                position=len(bars),
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s",
            )
        bars[order].update(t - bars[order].n)

    t0 = time.perf_counter()
    try:
        data = reproduce(
            args.output,
            base=base,
            t_final=t_final,
            jobs=args.jobs,
            progress=progress,
            scheduler=args.scheduler,
        )
    finally:
        for b in bars.values():
            b.close()
    if "claims" not in data:  # a run's worker died: no report
        print(f"stopped: {data['reason']}", file=sys.stderr)
        return EXIT_STOPPED
    _warn_checks(data["checks"])
    for row in data["claims"]:
        print(f"{row['claim']}: {row['verdict']}")
    print(f"report in {args.output / 'report.md'} ({time.perf_counter() - t0:.0f} s)")
    if not data["complete"]:
        print(f"stopped: {data['reason']}", file=sys.stderr)
        return EXIT_STOPPED
    return EXIT_OK


def cmd_diagram(args) -> int:
    from drake_el.builder import build_diagram
    from drake_el.results import DIAGRAM_FILES, check_output_folder, write_diagram
    from drake_el.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    # A results folder's diagram.dot belongs to its run: replacing it would
    # leave the folder describing one system and drawing another.
    check_output_folder(args.output, DIAGRAM_FILES, kind="diagram")
    args.output.mkdir(parents=True, exist_ok=True)
    files = write_diagram(args.output, build_diagram(scenario).diagram, args.max_depth)
    print(f"wrote {', '.join(files)} in {args.output}")
    return EXIT_OK


def cmd_check(args) -> int:
    from drake_el.scenario import load_scenario
    from drake_el.theory import failed_conditions, format_report, theory_report

    scenario = load_scenario(args.scenario)
    _note_slow_checks(scenario)
    report = theory_report(scenario)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_report(report))
    return EXIT_CONDITION if failed_conditions(report) else EXIT_OK


@guarded(_compare_layout)
def cmd_compare(args) -> int:
    from drake_el.compare import compare
    from drake_el.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    data = compare(
        args.output, scenario, t_final=args.t_final, jobs=args.jobs, scheduler=args.scheduler
    )
    print(f"wrote {args.output / 'compare.md'} and compare.png")
    for row in data["variants"]:
        print(f"  {row['label']}: {row['ended']}")
    return EXIT_OK if data["complete"] else EXIT_STOPPED


def cmd_study(args) -> int:
    from drake_el.study import load_study
    from drake_el.study_runs import run_study

    study = load_study(args.study)
    bar = {}

    def on_start(todo: int, done: int) -> None:
        print(f"study: {todo} case(s) to run, {done} done earlier", file=sys.stderr)
        if sys.stderr.isatty() and todo:
            from tqdm import tqdm

            bar["bar"] = tqdm(total=todo, desc="cases", unit="case")

    def on_case(ended: int, total: int, failed: int) -> None:
        if "bar" in bar:
            bar["bar"].update(ended - bar["bar"].n)
            bar["bar"].set_postfix(failed=failed)

    try:
        data = run_study(
            study,
            args.output,
            t_final=args.t_final,
            scheduler=args.scheduler,
            jobs=args.jobs,
            on_start=on_start,
            on_case=on_case,
        )
    finally:
        if "bar" in bar:
            bar["bar"].close()
    print(
        f"study: {data['num_cases']} cases ({data['ran_now']} run now, {data['resumed']} "
        f"done earlier, {data['stopped_early']} stopped early, {data['failed']} failed); "
        f"tables in {args.output / 'runs.csv'}, {args.output / 'study.md'}"
    )
    return EXIT_STOPPED if data["failed"] else EXIT_OK


def cmd_replay(args) -> int:
    from drake_el.command_folders import check_output_file
    from drake_el.folder_kinds import subfolder_hint
    from drake_el.replay import drawable, publish, write_replay
    from drake_el.results import read_run
    from drake_el.scenario import ScenarioError

    hint = subfolder_hint(args.run_dir)
    if hint:  # a batch's folder: name its runs rather than "not a finished run"
        raise ScenarioError(f"{args.run_dir}: not a run folder: {hint}")
    output = args.output
    if output is None and not args.meshcat:
        output = args.run_dir / "replay.html"
    if output is not None:
        check_output_file(output)  # before the replay is made
    result = read_run(args.run_dir)
    if not drawable(result):  # a user's arm_factory: Python code, not in the folder
        raise ScenarioError(
            f"{args.run_dir}: its robot is {result.robot}, which a run folder cannot rebuild; "
            "call drake_el.replay.write_replay(result, path, arm_factory=...) from Python"
        )
    if output is not None:
        notes = []
        write_replay(result, output, notes=notes)
        print(f"wrote {output}")
        for line in notes:  # how the model files' robots are drawn
            print(line)
    if not args.meshcat:
        return EXIT_OK
    from pydrake.geometry import Meshcat, MeshcatParams

    meshcat = Meshcat(MeshcatParams(host="127.0.0.1"))
    notes = publish(result, meshcat)
    if output is None:
        for line in notes:
            print(line)
    print(f"replay at {meshcat.web_url()} (Ctrl-C to stop)", flush=True)
    while True:  # until Ctrl-C: main() answers it with exit code 130
        time.sleep(1.0)


COMMANDS = {
    "study": cmd_study,
    "simulate": cmd_simulate,
    "reproduce": cmd_reproduce,
    "diagram": cmd_diagram,
    "check": cmd_check,
    "compare": cmd_compare,
    "replay": cmd_replay,
}


def _bad_input_errors() -> tuple:
    try:
        from drake_el.errors import GraphError, ScenarioError
    except ImportError:  # not loaded: neither can have been raised
        return ()
    return (ScenarioError, GraphError)


def _error_line(text: str) -> None:
    """``text`` on stderr as one line: control characters of a user's input
    (a line or record separator in a flag, say) written as escapes."""
    line = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    print(line, file=sys.stderr)


def main(argv=None) -> int:
    with sigterm_as_ctrl_c():
        return _main(argv)


def _main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        load_libraries()
        return COMMANDS[args.command](args)
    except UsageError as e:
        _error_line(str(e))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("drake-el: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as e:
        _error_line(f"drake-el: {e.strerror or e}: {e.filename or ''}".rstrip(": "))
        return EXIT_BAD_INPUT
    except Exception as e:
        if interrupted(e):  # e.g. Ctrl-C inside a C++ module's initialisation
            print("drake-el: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        if isinstance(e, _bad_input_errors()):
            _error_line(f"drake-el: {e}")
            return EXIT_BAD_INPUT
        # a bug: one line, and the folder is marked incomplete
        msg = " ".join(str(e).split())
        _error_line(f"drake-el: internal error: {type(e).__name__}: {msg}")
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

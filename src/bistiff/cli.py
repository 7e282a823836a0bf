"""Command-line front end (thin): parses arguments, calls the library, writes files, maps errors to exit codes.

Exit codes: 0 success, 2 user error (bad input: one line on stderr, no traceback; --debug shows it),
3 solver or simulation failure (Ipopt's status and a hint), 130 interrupted (Ctrl-C or SIGTERM; no partial
files kept), 1 an internal error (a bug in bistiff, said as such; --debug shows the traceback).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import bistiff

__all__ = ["main"]

EXIT_BUG, EXIT_USER, EXIT_SOLVER, EXIT_INTERRUPTED = 1, 2, 3, 130


class UserError(Exception):
    """Bad input: reported as one line on stderr, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's usage errors: one line, exit code 2
        self.exit(EXIT_USER, f"bistiff: error: {message} (see bistiff --help)\n")


def printable(text: str) -> str:
    """``text`` with its control characters escaped as Python writes them: a file's names never reach a terminal raw."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def _progress(msg: str) -> None:
    print(printable(msg), file=sys.stderr, flush=True)


def _say(msg: str) -> None:
    """A result line, on stdout."""
    print(printable(msg), flush=True)


def _configs() -> dict[str, Path]:
    from bistiff.experiments.config import shipped_files

    return shipped_files()


def _load(path: str):
    from bistiff.experiments.config import load

    shipped = _configs()
    if not Path(path).is_file() and path in shipped:  # `bistiff run sim1` runs the shipped file (a folder
        path = str(shipped[path])                      # named sim1 does not shadow it)
    return load(path)


def _check(args) -> int:
    from bistiff.design.table import design_study
    from bistiff.robustness.spec import robustness_spec

    exp = _load(args.experiment)
    exp.problem()  # cross-checks that need the system (state names of state_bounds)
    for name, read in (("design", design_study), ("robustness", robustness_spec)):  # the studies' own tables
        if name in exp.source:
            read(exp)
    stages = " -> ".join(m.name for m in exp.modes) if exp.modes else "one stage"
    links = "1 link" if exp.chain.n == 1 else f"{exp.chain.n} links"
    _say(f"ok: {exp.name}: {exp.kind}, {links}, t_f = {exp.t_f:g} s, {stages}, "
          f"objective {exp.objective.name}")
    return 0


def _run(args) -> int:
    from bistiff.experiments.runner import run_experiment

    exp = _load(args.experiment)
    out = run_experiment(exp, Path(args.out), force=args.force, progress=_progress, mujoco=not args.no_mujoco)
    _results(out, lambda s: f"{exp.name}: v_TCP(t_f) = {s['v_tcp']:.4f} m/s (optimiser), "
                            f"{s['replay_v_tcp']:.4f} replayed")
    return 0


def _results(out: Path, headline) -> None:
    """The headline result, MuJoCo's replay of it and where the summary is: on stdout (progress is on stderr)."""
    import json

    s = json.loads((Path(out) / "summary.json").read_text())
    _say(headline(s))
    m = s.get("mujoco") or {}
    if "v_tcp_mujoco" in m:
        _say(f"MuJoCo: v_TCP(t_f) = {m['v_tcp_mujoco']:.4f} m/s ({m['rel_diff']:+.1e} from bistiff's)")
    _say(f"summary: {Path(out) / 'summary.json'}")


def _simulate(args) -> int:
    from bistiff.experiments.runner import simulate_experiment

    exp = _load(args.experiment)
    out = simulate_experiment(exp, Path(args.out), force=args.force, progress=_progress, mujoco=not args.no_mujoco)
    _results(out, lambda s: f"{exp.name}: v_TCP(t_end) = {s['v_tcp']:.4f} m/s (simulated)")
    return 0


def _discover(args) -> int:
    from bistiff.discover import discover

    exp = _load(args.experiment)
    summary = discover(exp, Path(args.out), max_length=args.max_length,
                       intervals_per_stage=(15 if args.intervals is None else args.intervals),
                       scheduler=args.scheduler, workers=args.workers,
                       contact_implicit=args.contact_implicit, progress=_progress)
    best = summary["best"]
    if best:
        _say(f"{exp.name}: best {' -> '.join(best['effective_sequence'])} at {best['v_tcp']:.4f} m/s; "
              f"{summary['n_distinct_optima']} distinct optima of {summary['n_sequences']} sequences; "
              f"wrote {args.out}")
    return 0


def _design(args) -> int:
    from bistiff.design.run import design

    exp = _load(args.experiment)  # validates the file first
    summary = design(exp, Path(args.out), scheduler=args.scheduler, workers=args.workers, progress=_progress)
    o = summary["optimum"]
    names = {"stiffness": "K", "spring_inertia": "J_s"}
    shown = ", ".join(f"{names[k]} = {'/'.join(f'{x:.4g}' for x in o[k])}" for k in names if o.get(k))
    _say(f"{exp.name}: co-design {o['v_tcp']:.4f} m/s at {shown} ({o['ipopt_status']}); "
          f"wrote {Path(args.out) / 'design'}")
    return 0


def _robustness(args) -> int:
    from bistiff.robustness.run import CONTROLLERS, robustness

    exp = _load(args.experiment)  # validates the file first
    s = robustness(exp, Path(args.out), samples=args.samples, seed=args.seed, workers=args.workers,
                   scheduler=args.scheduler, progress=_progress)
    ran = [c for c in CONTROLLERS if c in s]
    parts = ", ".join(f"{c} p5 {s[c]['v_tcp_p5']:.3f} m/s ({100 * s[c]['success_rate']:.0f} % >= 95 %)" for c in ran)
    if "oracle" in s:
        parts += f", re-planned on the true plant p5 {s['oracle']['v_tcp_p5']:.3f} m/s"
    _say(f"{exp.name}: nominal {s[ran[0]]['v_tcp_nominal']:.4f} m/s; {parts}; wrote "
          f"{Path(args.out) / 'robustness'}")
    return 0


def _first_sentence(text: str) -> str:
    """The first sentence of a file's leading comment block (which may run over several lines)."""
    lines = text.splitlines()
    head = lines[:next((i for i, ln in enumerate(lines) if not ln.startswith("#")), len(lines))]
    words = " ".join(b for b in (ln.lstrip("#").strip() for ln in head) if b)
    end = words.find(". ")
    return words if end < 0 else words[:end + 1]


def _experiments(args) -> int:
    shipped = _configs()
    if args.action == "list":
        for name, path in sorted(shipped.items()):
            _say(f"{name:10s} {_first_sentence(path.read_text())}")
        return 0
    if args.name not in shipped:
        raise UserError(f"experiment {args.name!r}: not shipped; choose one of {', '.join(sorted(shipped))}")
    sys.stdout.write(shipped[args.name].read_text())
    return 0


def _describe(args) -> int:
    from bistiff.engine.io import write_json
    from bistiff.paper.describe import describe_paper_model

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "model.json", describe_paper_model())
    _say(f"wrote {out / 'model.json'}")
    return 0


def _animate(args) -> int:
    from bistiff.engine.motion import rerender

    folder = Path(args.folder)
    if not folder.is_dir():
        raise UserError(f"{folder}: no such folder")
    if not 1 <= args.fps <= 240:
        raise UserError(f"--fps = {args.fps}: must be an integer in 1..240")
    if not 0.01 <= args.slowdown <= 1000:
        raise UserError(f"--slowdown = {args.slowdown:g}: must be in 0.01..1000")
    from bistiff.engine.io import output_lock

    try:
        with output_lock(folder, replaceable=False):  # another run writing the folder: refused, named
            done = rerender(folder, fps=args.fps, slowdown=args.slowdown, progress=_progress)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    for e in done:
        _say(f"{folder / e['stem']}: {', '.join(e['files'])}")
    return 0


def _reproduce(args) -> int:
    from bistiff.paper.reproduce import reproduce

    return reproduce(args.what, Path(args.out), quick=args.quick, mujoco=not args.no_mujoco)


def _mujoco(args) -> int:
    from bistiff.paper.second_opinion import replay_folder

    for s in replay_folder(Path(args.folder), None if args.out is None else Path(args.out), timestep=args.timestep,
                           clutch=args.clutch, progress=_progress):
        _say(f"{s['plan']}: v_TCP(t_f) = {s['v_tcp_mujoco']:.6f} m/s in MuJoCo, {s['v_tcp_bistiff']:.6f} in "
             f"bistiff (rel_diff {s['rel_diff']:+.2e})")
    return 0


def _budget_arg(c: argparse.ArgumentParser) -> None:
    c.add_argument("--max-seconds", type=float, default=None,
                   help="wall-clock budget of the whole command (guesses, scans, solves, simulations, writing); "
                        "when it runs out the command stops with exit code 3 and keeps no partial results")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="bistiff", description=bistiff.__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"bistiff {bistiff.__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def experiment_cmd(name, help_, func, out=True):
        c = sub.add_parser(name, help=help_)
        c.add_argument("experiment", help="experiment TOML file (or the name of a shipped one, e.g. sim1)")
        if out:
            c.add_argument("--out", required=True, help="output folder")
            c.add_argument("--force", action="store_true", help="replace another experiment's results in --out")
            c.add_argument("--no-mujoco", action="store_true", help="skip MuJoCo's replay of the plan (OUT/mujoco)")
            _budget_arg(c)
        c.set_defaults(func=func)

    experiment_cmd("run", "solve, replay and plot one experiment", _run)
    experiment_cmd("simulate", "simulate a given schedule (controls, switching times, clutch commands)", _simulate)
    experiment_cmd("check", "validate an experiment file without solving", _check, out=False)

    def study_cmd(name, help_, experiment, out, func):
        """A study's command: the experiment, and the options every study shares (``bistiff.engine.study``)."""
        c = sub.add_parser(name, help=help_)
        c.add_argument("experiment", help=experiment)
        c.add_argument("--out", required=True, help=f"output folder ({out}; its cases are kept: reruns resume)")
        c.add_argument("--workers", type=int, default=None, help="local processes, 1..256 (default: all cores)")
        c.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://HOST:PORT")
        _budget_arg(c)
        c.set_defaults(func=func)
        return c

    dsc = study_cmd("discover", "enumerate clutch mode sequences, solve each, rank them",
                    "experiment TOML file (its problem.modes are ignored)", "writes OUT", _discover)
    dsc.add_argument("--max-length", type=int, required=True, help="longest sequence (stages)")
    dsc.add_argument("--intervals", type=int, default=None, help="collocation intervals per stage (default 15)")
    dsc.add_argument("--contact-implicit", action="store_true",
                     help="also let the optimiser choose the clutch states (relaxed complementarity), then polish")
    study_cmd("design", "co-optimise the actuator's stiffness and spring inertia with the motion; Pareto fronts and "
                        "the actuator map", "experiment TOML file with a [design] table (or a shipped one: design)",
              "writes OUT/design", _design)
    rob = study_cmd("robustness", "Monte Carlo of the plan's open loop and LQR controllers over model and timing "
                                  "errors", "experiment TOML file with a [robustness] table (or a shipped one)",
                    "writes OUT/robustness", _robustness)
    rob.add_argument("--samples", type=int, default=None, help="number of samples (default: the table's)")
    rob.add_argument("--seed", type=int, default=None, help="seed of the samples (default: the table's)")

    _add_tools(sub)
    return p


def _add_tools(sub) -> None:
    """The commands that are not experiments: experiments, describe, animate, reproduce."""
    e = sub.add_parser("experiments", help="the experiment files shipped with bistiff")
    e_sub = e.add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=_Parser)
    e_sub.add_parser("list", help="list them")
    show = e_sub.add_parser("show", help="print one, to start from")
    show.add_argument("name")
    e.set_defaults(func=_experiments)

    d = sub.add_parser("describe", help="write the paper model's parameters, modes and constraint matrices")
    d.add_argument("--out", default="runs", help="output folder (default: runs)")
    d.set_defaults(func=_describe)

    a = sub.add_parser("animate", help="re-render the animations of a run's folder from its states CSVs")
    a.add_argument("folder", help="a folder written by run, simulate, reproduce (runs/sim1, ...) or discover "
                                  "(its trajectories/)")
    a.add_argument("--fps", type=int, default=50, help="frames per second (default 50)")
    a.add_argument("--slowdown", type=float, default=10.0, help="slow motion factor (default 10; raised when an "
                                                                "animation would exceed 1000 frames)")
    _budget_arg(a)
    a.set_defaults(func=_animate)

    r = sub.add_parser("reproduce", help="reproduce the paper's simulations (and the report)")
    r.add_argument("what", nargs="?", default="all", choices=["all", "sim1", "sim2", "sim3", "design"])
    r.add_argument("--out", default="runs", help="output folder (default: runs)")
    r.add_argument("--quick", action="store_true", help="coarse grids, for smoke tests")
    r.add_argument("--no-mujoco", action="store_true", help="skip MuJoCo's replays of the plans (simN/mujoco*)")
    _budget_arg(r)
    r.set_defaults(func=_reproduce)

    m = sub.add_parser("mujoco", help="replay every plan of a results folder in MuJoCo (DIR/mujoco*)")
    m.add_argument("folder", help="a folder of run, simulate, reproduce (runs/sim1, runs/sim3) or design (runs/design)")
    m.add_argument("--out", default=None, help="where mujoco/ (or mujoco_<plan>/) goes (default: the folder)")
    m.add_argument("--timestep", type=float, default=None, help="MuJoCo's time step, s (default 1e-4)")
    m.add_argument("--clutch", choices=["ideal", "friction"], default=None,
                   help="clutch model (default: each plan's own; Simulation 3's plans run on friction clutches)")
    _budget_arg(m)
    m.set_defaults(func=_mujoco)


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """The ``bistiff`` command; returns the exit code (module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    seconds = getattr(args, "max_seconds", None)
    if seconds is not None and not (seconds > 0 and seconds < float("inf")):
        print(f"bistiff: error: --max-seconds = {seconds:g}: must be a finite number of seconds > 0", file=sys.stderr)
        return EXIT_USER
    from bistiff.budget import wall_budget
    from bistiff.watchdog import Watchdog

    # the application, not the library, owns the process: SIGTERM stops a run like Ctrl-C does, and a
    # watchdog ends it when the main thread cannot be stopped (inside a long C++ call) within its grace
    previous = signal.signal(signal.SIGTERM, _sigterm)
    watchdog = Watchdog(seconds, interrupted_code=EXIT_INTERRUPTED, budget_code=EXIT_SOLVER)
    try:
        with watchdog, wall_budget(seconds):
            return _dispatch(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


# the studies, whose cases are kept on an interruption (a rerun resumes): their folder under --out
_STUDY_FOLDER = {"discover": "", "design": "design", "robustness": "robustness"}
_RESUMABLE = {cmd: (lambda args, sub=sub: Path(args.out) / sub / "cases") for cmd, sub in _STUDY_FOLDER.items()}


def _dispatch(args) -> int:
    from bistiff.budget import BudgetExceeded
    from bistiff.engine.io import OutputRefused
    from bistiff.errors import IntegrationError, SolveFailed, TooLarge
    from bistiff.experiments.config import ConfigError
    from bistiff.mujoco.replay import MujocoMissing

    def fail(code: int, msg: str) -> int:
        if args.debug:
            raise
        print(printable(msg), file=sys.stderr)
        return code

    try:
        return args.func(args)
    except KeyboardInterrupt:
        if args.command in _RESUMABLE:  # their case files are kept by design: a rerun resumes from them
            print(f"bistiff: interrupted; the cases solved so far are kept in {_RESUMABLE[args.command](args)} "
                  "(a rerun computes only the rest); no summary was written", file=sys.stderr)
        else:
            print("bistiff: interrupted; no partial results were kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BudgetExceeded as exc:
        kept = {"reproduce": f"the simulations completed before it are kept in {getattr(args, 'out', '')}, "
                             "nothing partial",
                "animate": "the animations drawn before it are kept; nothing partial"}.get(
            args.command, "no partial results were kept")
        if args.command in _RESUMABLE:
            kept = f"the cases solved so far are kept in {_RESUMABLE[args.command](args)}"
        return fail(EXIT_SOLVER, f"bistiff: stopped: {exc}; {kept}")
    except SolveFailed as exc:
        return fail(EXIT_SOLVER, f"bistiff: {exc}")
    except IntegrationError as exc:
        return fail(EXIT_SOLVER, f"bistiff: simulation failed: {exc}")
    except MujocoMissing as exc:
        return fail(EXIT_SOLVER, f"bistiff: {exc} (or skip the replay with --no-mujoco)")
    except (UserError, ConfigError, OutputRefused, TooLarge) as exc:
        return fail(EXIT_USER, f"bistiff: error: {exc}")
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        return fail(EXIT_USER, f"bistiff: error: {where}{exc.strerror or exc}")
    except Exception as exc:  # not bad input: a bug in bistiff, and said so
        return fail(EXIT_BUG, f"bistiff: internal error ({type(exc).__name__}: {exc}); this is a bug in "
                              "bistiff, please report it (--debug shows the traceback)")


if __name__ == "__main__":
    sys.exit(main())

"""Command-line front end (thin): parses arguments, calls the library, writes files, maps errors to exit codes.

Exit codes: 0 success, 2 user error (bad input: one line on stderr, no traceback; --debug shows it),
3 solver or simulation failure (Ipopt's status and a hint), 130 interrupted (Ctrl-C or SIGTERM; no partial
files kept), 141 stdout closed by its reader (``| head``: stopped quietly, as a shell tool killed by SIGPIPE),
1 an internal error (a bug in bistiff, said as such; --debug shows the traceback).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import bistiff.commands as cmd
from bistiff.commands import UserError, printable
from bistiff.version import SUMMARY, __version__

__all__ = ["main", "build_parser", "UserError", "printable"]

EXIT_BUG, EXIT_USER, EXIT_SOLVER, EXIT_INTERRUPTED, EXIT_PIPE = 1, 2, 3, 130, 141


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's usage errors: one line, exit code 2
        self.exit(EXIT_USER, f"bistiff: error: {message} (see bistiff --help)\n")


def _budget_arg(c: argparse.ArgumentParser) -> None:
    c.add_argument("--max-seconds", type=float, default=None,
                   help="wall-clock budget of the whole command (guesses, scans, solves, simulations, writing); "
                        "when it runs out the command stops with exit code 3 and keeps no partial results")


def _identify_commands(sub) -> None:
    """``bistiff identify``, ``bistiff excite`` and ``bistiff mpc-bench``.

    The robot's parameters from recordings, what to record, and the controller a robot runs, timed.
    """
    ident = sub.add_parser("identify", help="identify the robot's parameters from recordings ([identify] table)")
    ident.add_argument("experiment", help="experiment TOML file with an [identify] table")
    ident.add_argument("--out", required=True, help="output folder (identification.json, identified.toml, figures)")
    _budget_arg(ident)
    ident.set_defaults(func=cmd.identify)
    exc = sub.add_parser("excite", help="the commands to record for an identification ([identify] table's free "
                                        "parameters): a multisine and a clutch schedule chosen for the information")
    exc.add_argument("experiment", help="experiment TOML file with an [identify] table")
    exc.add_argument("--out", required=True, help="output folder (excitation.csv, excitation.json, a figure)")
    exc.add_argument("--duration", type=float, default=4.0, help="seconds to record (default 4)")
    exc.add_argument("--rate", type=float, default=1000.0, help="sample rate, Hz (default 1000)")
    exc.add_argument("--candidates", type=int, default=8, help="candidate excitations to choose from (default 8)")
    exc.add_argument("--seed", type=int, default=0, help="seed of the candidates (default 0)")
    exc.add_argument("--channels", default="q,theta",
                     help="the channels the robot measures, comma-separated (default q,theta)")
    _budget_arg(exc)
    exc.set_defaults(func=cmd.excite)
    mb = sub.add_parser("mpc-bench", help="the real-time MPC (bistiff.control.Controller) against the simulator in a "
                                          "1 kHz loop: the speed it reaches and its phases' timing histogram")
    mb.add_argument("experiment", help="experiment TOML file (a BSA, objective max_tcp_speed, no limits)")
    mb.add_argument("--period", type=float, default=0.005, help="seconds between MPC steps (default 0.005)")
    mb.add_argument("--rate", type=float, default=1000.0, help="the loop's rate, Hz (default 1000)")
    mb.add_argument("--out", default=None, help="also write OUT/mpc_bench.json (the steps' times, the speed)")
    _budget_arg(mb)
    mb.set_defaults(func=cmd.mpc_bench)


def build_parser() -> argparse.ArgumentParser:
    """The ``bistiff`` command's argument parser, its subcommands bound to ``bistiff.commands``."""
    p = _Parser(prog="bistiff", description=SUMMARY)
    p.add_argument("--version", action="version", version=f"bistiff {__version__}")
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

    experiment_cmd("run", "solve, replay and plot one experiment", cmd.run)
    experiment_cmd("simulate", "simulate a given schedule (controls, switching times, clutch commands)", cmd.simulate)
    experiment_cmd("check", "validate an experiment file without solving", cmd.check, out=False)
    _identify_commands(sub)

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
                    "experiment TOML file (its problem.modes are ignored)", "writes OUT", cmd.discover)
    dsc.add_argument("--max-length", type=int, required=True, help="longest sequence (stages)")
    dsc.add_argument("--intervals", type=int, default=None, help="collocation intervals per stage (default 15)")
    dsc.add_argument("--contact-implicit", action="store_true",
                     help="also let the optimiser choose the clutch states (relaxed complementarity), then polish")
    study_cmd("design", "co-optimise the actuator's stiffness and spring inertia with the motion; Pareto fronts and "
                        "the actuator map", "experiment TOML file with a [design] table (or a shipped one: design)",
              "writes OUT/design", cmd.design)
    rob = study_cmd("robustness", "Monte Carlo of the plan's open loop, LQR and MPC controllers over model and "
                                  "timing errors", "experiment TOML file with a [robustness] table (or a shipped one)",
                    "writes OUT/robustness", cmd.robustness)
    rob.add_argument("--samples", type=int, default=None, help="number of samples (default: the table's)")
    rob.add_argument("--seed", type=int, default=None, help="seed of the samples (default: the table's)")
    rob.add_argument("--realtime", action="store_true",
                     help="the mpc controller applies each plan only after its measured solve time")

    _add_tools(sub)
    return p


def _add_tools(sub) -> None:
    """The commands that are not experiments: experiments, describe, animate, reproduce."""
    e = sub.add_parser("experiments", help="the experiment files shipped with bistiff")
    e_sub = e.add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=_Parser)
    e_sub.add_parser("list", help="list them")
    show = e_sub.add_parser("show", help="print one, to start from")
    show.add_argument("name")
    e.set_defaults(func=cmd.experiments)

    d = sub.add_parser("describe", help="write the paper model's parameters, modes and constraint matrices")
    d.add_argument("--out", default="runs", help="output folder (default: runs)")
    d.set_defaults(func=cmd.describe)

    a = sub.add_parser("animate", help="re-render the animations of a run's folder from its states CSVs")
    a.add_argument("folder", help="a folder written by run, simulate, reproduce (runs/sim1, ...) or discover "
                                  "(its trajectories/)")
    a.add_argument("--fps", type=int, default=50, help="frames per second (default 50)")
    a.add_argument("--slowdown", type=float, default=10.0, help="slow motion factor (default 10; raised when an "
                                                                "animation would exceed 1000 frames)")
    _budget_arg(a)
    a.set_defaults(func=cmd.animate)

    r = sub.add_parser("reproduce", help="reproduce the paper's simulations (and the report)")
    r.add_argument("what", nargs="?", default="all", choices=["all", "sim1", "sim2", "sim3", "design"])
    r.add_argument("--out", default="runs", help="output folder (default: runs)")
    r.add_argument("--quick", action="store_true", help="coarse grids, for smoke tests")
    r.add_argument("--no-mujoco", action="store_true", help="skip MuJoCo's replays of the plans (simN/mujoco*)")
    _budget_arg(r)
    r.set_defaults(func=cmd.reproduce)

    m = sub.add_parser("mujoco", help="replay every plan of a results folder in MuJoCo (DIR/mujoco*)")
    m.add_argument("folder", help="a folder of run, simulate, reproduce (runs/sim1, runs/sim3) or design (runs/design)")
    m.add_argument("--out", default=None, help="where mujoco/ (or mujoco_<plan>/) goes (default: the folder)")
    m.add_argument("--timestep", type=float, default=None, help="MuJoCo's time step, s (default 1e-4)")
    m.add_argument("--clutch", choices=["ideal", "friction"], default=None,
                   help="clutch model (default: each plan's own; Simulation 3's plans run on friction clutches)")
    _budget_arg(m)
    m.set_defaults(func=cmd.mujoco)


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


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush of a closed pipe says nothing."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file descriptor (a test's StringIO): nothing to silence
        pass
    finally:
        os.close(devnull)


def _dispatch(args) -> int:
    from bistiff.budget import BudgetExceeded
    from bistiff.engine.io import OutputRefused
    from bistiff.errors import CompilerMissing, IntegrationError, SolveFailed, TooLarge
    from bistiff.experiments.config import ConfigError
    from bistiff.mujoco.replay import MujocoMissing

    def fail(code: int, msg: str) -> int:
        if args.debug:
            raise
        print(printable(msg), file=sys.stderr)
        return code

    def interrupted() -> int:
        if args.command in _RESUMABLE:  # their case files are kept by design: a rerun resumes from them
            print(f"bistiff: interrupted; the cases solved so far are kept in {_RESUMABLE[args.command](args)} "
                  "(a rerun computes only the rest); no summary was written", file=sys.stderr)
        else:
            print("bistiff: interrupted; no partial results were kept", file=sys.stderr)
        return EXIT_INTERRUPTED

    try:
        return args.func(args)
    except BrokenPipeError:  # stdout's reader went away (``bistiff experiments list | head``): stop quietly
        _silence_stdout()
        return EXIT_PIPE
    except KeyboardInterrupt:
        return interrupted()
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
    except (UserError, ConfigError, OutputRefused, TooLarge, CompilerMissing) as exc:
        return fail(EXIT_USER, f"bistiff: error: {exc}")
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        return fail(EXIT_USER, f"bistiff: error: {where}{exc.strerror or exc}")
    except Exception as exc:  # not bad input: a bug in bistiff, and said so
        if isinstance(exc, SystemError) and isinstance(exc.__cause__, KeyboardInterrupt):
            # the signal's KeyboardInterrupt raised while a C extension (CasADi's wrapper) was returning: CPython
            # reports that as "returned a result with an exception set", the interrupt its cause
            return interrupted()
        return fail(EXIT_BUG, f"bistiff: internal error ({type(exc).__name__}: {exc}); this is a bug in "
                              "bistiff, please report it (--debug shows the traceback)")


if __name__ == "__main__":
    sys.exit(main())

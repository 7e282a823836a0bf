"""The commands behind the command line: each reads its experiment, calls the library and says its results.

Results go to stdout, progress to stderr; every command that writes a summary ends with the summary's path
(``summary: PATH``), so a script can find it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from bistiff.files import not_a_folder

__all__ = ["UserError", "printable", "robustness_headline", "check", "run", "simulate", "discover", "design",
           "identify", "excite", "robustness", "experiments", "describe", "animate", "reproduce", "mujoco"]


class UserError(Exception):
    """Bad input: reported as one line on stderr, exit code 2."""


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


def check(args) -> int:
    """``bistiff check``: validate a file (every table, those of the studies and [simulate] too)."""
    from bistiff.design.table import design_study
    from bistiff.identify.spec import identify_spec
    from bistiff.robustness.spec import robustness_spec

    exp = _load(args.experiment)
    exp.problem()  # cross-checks that need the system (state names of state_bounds)
    readers = {"design": design_study, "robustness": robustness_spec, "identify": identify_spec,
               "simulate": lambda e: e.simulate}
    for name, read in readers.items():  # the tables only some commands read: checked here all the same
        if name in exp.source:
            read(exp)
    stages = " -> ".join(m.name for m in exp.modes) if exp.modes else "one stage"
    links = "1 link" if exp.chain.n == 1 else f"{exp.chain.n} links"
    _say(f"ok: {exp.name}: {exp.kind}, {links}, t_f = {exp.t_f:g} s, {stages}, "
          f"objective {exp.objective.name}")
    return 0


def run(args) -> int:
    """``bistiff run``: solve, replay, plot; the speeds and the summary's path on stdout."""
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
        verdict = "" if m.get("agrees", True) else f"; disagrees, beyond {m['tolerance']:g}"
        _say(f"MuJoCo: v_TCP(t_f) = {m['v_tcp_mujoco']:.4f} m/s ({m['rel_diff']:+.1e} from bistiff's{verdict})")
    _say(f"summary: {Path(out) / 'summary.json'}")


def simulate(args) -> int:
    """``bistiff simulate``: run a given schedule; the speed and the summary's path on stdout."""
    from bistiff.experiments.simulating import simulate_experiment

    exp = _load(args.experiment)
    out = simulate_experiment(exp, Path(args.out), force=args.force, progress=_progress, mujoco=not args.no_mujoco)
    _results(out, lambda s: f"{exp.name}: v_TCP(t_end) = {s['v_tcp']:.4f} m/s (simulated)")
    return 0


def identify(args) -> int:
    """``bistiff identify``: fit the [identify] table's parameters; the status, the estimates, the files."""
    from bistiff.identify.run import identify as run_identify

    exp = _load(args.experiment)
    s = run_identify(exp, Path(args.out), progress=_progress)
    _say(f"{exp.name}: identification {s['status']} in {s['iterations']} iterations, {s['seconds']:.1f} s")
    def shown(x, e) -> str:
        return "not identified" if x is None else f"{x:.6g} ± {e:.2g}"

    for name, v in s["estimates"].items():
        sd = s["std"][name]
        if isinstance(v, list):
            _say(f"  {name}: " + ", ".join(shown(x, e) for x, e in zip(v, sd, strict=True)))
        else:
            _say(f"  {name}: {shown(v, sd)}")
    for u in s["identifiability"]["unidentified"]:
        _say(f"  not identified: {' + '.join(f'{c:+.2f} {k}' for k, c in u['combination'].items())}: {u['why']}")
    _say(f"summary: {Path(args.out) / 'identification.json'}")
    return 0


def excite(args) -> int:
    """``bistiff excite``: the excitation to record; the predicted standard errors and the files."""
    from bistiff.identify.excite import ExciteOptions
    from bistiff.identify.excite import excite as run_excite
    from bistiff.identify.recording import CHANNELS

    exp = _load(args.experiment)
    channels = tuple(c.strip() for c in args.channels.split(",") if c.strip())
    bad = [c for c in channels if c not in CHANNELS]
    if bad or not channels:
        raise UserError(f"--channels {args.channels!r}: name measured channels of {', '.join(CHANNELS)}")
    for name, v, low in (("--duration", args.duration, 0.0), ("--rate", args.rate, 0.0)):
        if not v > low or v != v or v == float("inf"):
            raise UserError(f"{name} = {v}: must be a positive number")
    if args.candidates < 1:
        raise UserError(f"--candidates = {args.candidates}: must be at least 1")
    s = run_excite(exp, Path(args.out), ExciteOptions(duration=args.duration, rate=args.rate,
                                                      candidates=args.candidates, seed=args.seed,
                                                      channels=channels), progress=_progress)
    _say(f"{exp.name}: excitation {s['chosen'] + 1} of {len(s['candidates'])} (log det {s['log_det']:.2f}); "
         "predicted standard errors:")
    for name, sd in s["predicted_std"].items():
        _say(f"  {name}: {sd:.3g}")
    _say(f"commands: {Path(args.out) / 'excitation.csv'}")
    return 0


def discover(args) -> int:
    """``bistiff discover``: enumerate, solve and rank mode sequences; the best and the summary's path."""
    from bistiff.discover.run import discover as run_discover

    exp = _load(args.experiment)
    summary = run_discover(exp, Path(args.out), max_length=args.max_length,
                       intervals_per_stage=(15 if args.intervals is None else args.intervals),
                       scheduler=args.scheduler, workers=args.workers,
                       contact_implicit=args.contact_implicit, progress=_progress)
    best = summary["best"]
    if best:
        _say(f"{exp.name}: best {' -> '.join(best['effective_sequence'])} at {best['v_tcp']:.4f} m/s; "
             f"{summary['n_distinct_optima']} distinct optima of {summary['n_sequences']} sequences")
    else:
        _say(f"{exp.name}: no sequence converged of {summary['n_sequences']}")
    _say(f"summary: {Path(args.out) / 'summary.json'}")
    return 0


def design(args) -> int:
    """``bistiff design``: the co-design study; the optimum and the summary's path."""
    from bistiff.design.run import design as run_design

    exp = _load(args.experiment)  # validates the file first
    summary = run_design(exp, Path(args.out), scheduler=args.scheduler, workers=args.workers, progress=_progress)
    o = summary["optimum"]
    names = {"stiffness": "K", "spring_inertia": "J_s"}
    shown = ", ".join(f"{names[k]} = {'/'.join(f'{x:.4g}' for x in o[k])}" for k in names if o.get(k))
    _say(f"{exp.name}: co-design {o['v_tcp']:.4f} m/s at {shown} ({o['ipopt_status']})")
    _say(f"summary: {Path(args.out) / 'design' / 'summary.json'}")
    return 0


def mpc_bench(args) -> int:
    """``bistiff mpc-bench``: the real-time MPC in a loop against the simulator; its speed and timing histogram."""
    from bistiff.control.controller import Controller, histogram, run_loop

    exp = _load(args.experiment)
    if not (0 < args.period <= exp.t_f) or not (0 < args.rate <= 1e5):
        raise UserError(f"--period {args.period:g} s, --rate {args.rate:g} Hz: a period within the horizon "
                        f"({exp.t_f:g} s) and a rate in (0, 100000] Hz")
    try:
        ctrl = Controller(exp)
    except ValueError as exc:
        raise UserError(f"{args.experiment}: {exc}") from None
    tr, st = run_loop(ctrl, period=args.period, rate=args.rate)
    v, plan = tr.final("v_tcp"), ctrl.offline.v_tcp
    _say(f"{exp.name}: {st['steps']} MPC steps every {args.period * 1e3:g} ms in a {args.rate:g} Hz loop: v_TCP(t_f) "
         f"= {v:.4f} m/s, the plan {plan:.4f} ({v / plan - 1:+.2%})")
    for name, what in (("feedback_ms", "feedback (measurement to command)"), ("prepare_ms", "prepare (before it)")):
        s = st[name]
        _say(f"{what}: median {s['median']:.3f} ms, p99 {s['p99']:.3f} ms, max {s['max']:.3f} ms")
    paths = st["qp_paths"]
    _say(f"QPs solved in the preparation: {paths['predicted']} of {st['steps']} (the rest by the QP solver); "
         f"derivatives {'compiled' if st['compiled'] else 'interpreted (no C compiler)'}")
    _say("feedback phase, ms:")
    for line in histogram(ctrl.feedback_ms):
        _say(line)
    if args.out:
        from bistiff.engine.io import staged_dir, write_json
        from bistiff.engine.provenance import provenance

        with staged_dir(Path(args.out)) as d:
            write_json(d / "mpc_bench.json", {"name": exp.name, "period": args.period, "rate": args.rate,
                                              "v_tcp": v, "v_tcp_plan": plan, **st,
                                              "feedback_ms_steps": ctrl.feedback_ms,
                                              "prepare_ms_steps": ctrl.prepare_ms, "provenance": provenance(0.0)})
        _say(f"summary: {Path(args.out) / 'mpc_bench.json'}")
    return 0


def robustness(args) -> int:
    """``bistiff robustness``: the Monte Carlo study; its result in words and the summary's path."""
    from bistiff.robustness.run import CONTROLLERS
    from bistiff.robustness.run import robustness as run_robustness

    exp = _load(args.experiment)  # validates the file first
    s = run_robustness(exp, Path(args.out), samples=args.samples, seed=args.seed, workers=args.workers,
                       scheduler=args.scheduler, progress=_progress, realtime=True if args.realtime else None)
    for line in robustness_headline(exp.name, s, [c for c in CONTROLLERS if c in s]):
        _say(line)
    _say(f"summary: {Path(args.out) / 'robustness' / 'summary.json'}")
    return 0


def robustness_headline(name: str, s: dict, ran: list[str]) -> list[str]:
    """The robustness study's result in words, one line per controller.

    Per controller its 5th-percentile speed, the share of samples within 5 % of the nominal plan, and (with
    the bound) the same against each sample's re-planned optimum.
    """
    n = s[ran[0]]["samples"]
    lines = [f"{name}: {n} samples; the nominal plan reaches {s[ran[0]]['v_tcp_nominal']:.4f} m/s"]
    versus = s.get("oracle", {}).get("versus", {})
    for c in ran:
        r = s[c]
        line = (f"  {c.replace('_', ' ')}: 95 % of the samples reach {r['v_tcp_p5']:.3f} m/s or more (p5); "
                f"{100 * r['success_rate']:.0f} % of them reach 95 % of the nominal speed")
        if c in versus:
            v = versus[c]
            line += (f"; against each sample's bound (re-planned on its true plant): p5 {100 * v['ratio_p5']:.1f} %, "
                     f"median {100 * v['ratio_p50']:.1f} %, {100 * v['success_rate']:.0f} % of samples within 5 %")
        lines.append(line)
        if r.get("steps"):
            ms = r["step_solve_ms"]
            lines.append(f"  {c} steps: {r['steps']} re-plans, {ms['median']:.1f} ms per solve (median; p99 "
                         f"{ms['p99']:.1f}, max {ms['max']:.1f}), {r['step_failures']} failed (the plan kept)")
    if "oracle" in s:
        lines.append(f"  the bound itself: p5 {s['oracle']['v_tcp_p5']:.3f} m/s (no controller can beat it)")
    return lines


def _first_sentence(text: str) -> str:
    """The first sentence of a file's leading comment block (which may run over several lines)."""
    lines = text.splitlines()
    head = lines[:next((i for i, ln in enumerate(lines) if not ln.startswith("#")), len(lines))]
    words = " ".join(b for b in (ln.lstrip("#").strip() for ln in head) if b)
    end = words.find(". ")
    return words if end < 0 else words[:end + 1]


def experiments(args) -> int:
    """``bistiff experiments list|show``: the shipped experiment files."""
    shipped = _configs()
    if args.action == "list":
        for name, path in sorted(shipped.items()):
            _say(f"{name:10s} {_first_sentence(path.read_text())}")
        return 0
    if args.name not in shipped:
        raise UserError(f"experiment {args.name!r}: not shipped; choose one of {', '.join(sorted(shipped))}")
    sys.stdout.write(shipped[args.name].read_text())
    return 0


def describe(args) -> int:
    """``bistiff describe``: the paper model's parameters, modes and constraint matrices as JSON."""
    from bistiff.engine.io import write_json
    from bistiff.paper.describe import describe_paper_model

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "model.json", describe_paper_model())
    _say(f"summary: {out / 'model.json'}")
    return 0


def animate(args) -> int:
    """``bistiff animate``: re-render a folder's animations from its states CSVs."""
    from bistiff.engine.motion import rerender

    folder = Path(args.folder)
    if (why := not_a_folder(folder)) is not None:
        raise UserError(why)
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
    _say(f"summary: {folder / 'animations.json'}")
    return 0


def reproduce(args) -> int:
    """``bistiff reproduce``: the paper's simulations and the report; the report's and summaries' paths."""
    from bistiff.paper.reproduce import reproduce as run_reproduce

    paths = run_reproduce(args.what, Path(args.out), quick=args.quick, mujoco=not args.no_mujoco)
    _say(f"report: {' and '.join(str(p) for p in paths['report'])}")
    for summary in paths["summaries"]:
        _say(f"summary: {summary}")
    return 0


def mujoco(args) -> int:
    """``bistiff mujoco``: replay a folder's plans in MuJoCo; per plan the speeds and its summary's path."""
    from bistiff.experiments.plans import replay_folder

    for s in replay_folder(Path(args.folder), None if args.out is None else Path(args.out), timestep=args.timestep,
                           clutch=args.clutch, progress=_progress):
        verdict = "" if s["agrees"] else f"; disagrees, beyond {s['tolerance']:g}"
        _say(f"{s['plan']}: v_TCP(t_f) = {s['v_tcp_mujoco']:.6f} m/s in MuJoCo, {s['v_tcp_bistiff']:.6f} in "
             f"bistiff (rel_diff {s['rel_diff']:+.2e}{verdict})")
        _say(f"summary: {s['folder']}/summary.json")
    return 0



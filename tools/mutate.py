"""`make mutate`: mutation testing of the physics-critical modules with mutmut, in a copy of the tree.

Copies the committed tree (``git archive HEAD``) to ``build/mutate``, adds mutmut's configuration (the
modules and the tests below), runs ``mutmut run`` (resumable: a rerun continues where it stopped) and
writes ``build/mutate/score.json`` and ``score.md``: per module the mutants killed, survived, timed out
and not reached, and the score = killed / (killed + survived + timed out); beside it mutmut's own, which
counts a timeout as detected (a mutant whose tests use more than 2 x ``timeout_multiplier`` x (their
measured CPU time + ``timeout_constant``) of CPU; mutmut measures only the tests' call phase, not their
fixtures, so a timeout is not proof of a failing test).
``--only GLOB`` narrows the modules (e.g. ``--only 'src/bistiff/hybrid/*'``); ``--work DIR`` runs in another copy;
``--report`` only reports. ``survivors.md`` lists each surviving mutant's diff with its class: one of the
equivalence classes below (argued there and in docs/testing.md), or "open" (a test must kill it); the score
is given with and without the equivalent ones.

Not part of CI: a full run takes hours on two cores. The measured scores are in docs/testing.md.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "mutate"
MODULES = [  # the physics-critical modules (issue 18): the model, actuators, hybrid logic, simulators, power
    "src/bistiff/model/*",  # books, parameters and the experiment loader's validation
    "src/bistiff/actuators/*",
    "src/bistiff/hybrid/*",
    "src/bistiff/simulate/*",
    "src/bistiff/analysis/*",
    "src/bistiff/params.py",
    "src/bistiff/experiments/config.py",
]
# not tests/paper/test_sim3.py: its module fixture runs the quick Simulation 3 (~80 s with the friction plans), and
# mutmut's time estimate counts only the tests' call phase, not their fixtures: every mutant it reached timed out
# whether or not the tests would have failed. The friction paths it covered are in test_simulate.py's cases.
TESTS = [
    "tests/physics",
    "tests/simulate/test_simulate.py",
    "tests/simulate/test_friction_paths.py",
    "tests/simulate/test_stick_guard.py",  # the stick guard's dense search (missed_slip, issue 28)
    "tests/simulate/test_export.py",
    "tests/model/test_urdf.py",
    "tests/model/test_spatial.py",
    "tests/experiments/test_config_keys.py",
    "tests/experiments/test_config_fuzz.py",
    "tests/experiments/test_config_inprocess.py",
]


def set_work(path: Path) -> None:
    """Where the copy lives (several runs, e.g. of different modules, may go on side by side)."""
    global WORK
    WORK = path


def _config(only: list[str]) -> str:
    q = lambda xs: "[" + ", ".join(json.dumps(x) for x in xs) + "]"  # noqa: E731
    return ("\n[tool.mutmut]\n"
            'source_paths = ["src/bistiff"]\n'
            f"only_mutate = {q(only)}\n"
            f"pytest_add_cli_args_test_selection = {q(TESTS)}\n"
            'also_copy = ["examples"]\n'  # the loader's tests read the example files (URDFs)
            'pytest_add_cli_args = ["-p", "no:xdist", "-p", "no:cacheprovider", "-q", "-x"]\n'
            "timeout_multiplier = 2.0\n"
            "timeout_constant = 20.0\n")  # s of CPU for fixtures (a Sim. 1 solve), which the estimate leaves out


def prepare(only: list[str]) -> None:
    fresh = not (WORK / "pyproject.toml").exists()
    if fresh:
        WORK.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "archive", "HEAD"], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(WORK)], input=archive, check=True)
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True)
        (WORK / "COMMIT").write_text(head.stdout)  # the provenance of every score this copy gives
    py = WORK / "pyproject.toml"
    text = py.read_text().split("\n[tool.mutmut]\n")[0]
    py.write_text(text + _config(only))


def statuses(work: Path) -> dict[str, str]:
    """mutmut's status of every mutant in a copy (killed, survived, timeout, no tests, not checked, ...)."""
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=work, capture_output=True,
                         text=True).stdout
    pairs = (line.rsplit(":", 1) for line in out.splitlines() if ":" in line)
    return {name.strip(): st.strip() for name, st in pairs}


def module_of(name: str) -> str:
    return re.split(r"\.x(?:_|ǁ)", name, maxsplit=1)[0]


# Survivors argued equivalent: they change no value any caller can see. Each class is a pattern on the mutated line
# (and optionally on the mutant's name), with the argument; docs/testing.md repeats them. A survivor that matches
# none is open: a test must kill it.
_FIRST_STEP = ("the integrator's first-step guess and its carry-over between intervals: DOP853 adapts the step to "
               "rtol/atol from any first guess; only the number of rejected steps changes")
EQUIVALENT: list[tuple[str, str, str, str]] = [  # (class, mutant-name glob, regex on the mutated line, argument)
    ("casadi-name", "*", r"(sx_function|ca\.Function|\.sym)\(",
     "a name of a CasADi symbol, function, input or output changed: names enter no value, and a caller that looks "
     "an output up by name (FastFunction.out, f(x=...)[name]) fails at once when the name changes"),
    ("temp-name", "*", r"with_name\(path\.name \+ \"",
     "the name of the temporary file a result is written to before the rename: any name gives the same file"),
    ("posix-newline", "*", r"\.open\(\"w\", (newline=None)?\)|\.open\((newline=None, )?encoding=\"utf-8\"\)",
     "newline translation on or off: on POSIX (the supported platform) writing translates nothing, and the csv "
     "reader takes \\r\\n and \\n alike (no field of ours holds a line break)"),
    ("encoding-name", "*", r"encoding=\"UTF-8\"", "UTF-8 for utf-8: the same codec"),
    ("empty-column", "*", r"\.zeros\(\d+, \)",
     "SX.zeros(n, ) for SX.zeros(n, 1): CasADi's default second dimension is 1"),
    ("zip-strict", "*", r"zip\(.*strict=(None|False)|zip\(.*, \)",
     "zip over sequences of equal length by construction: strict= only asserts it"),
    ("first-step", "bistiff.simulate.*", r"first_step|h_last",
     _FIRST_STEP),
    ("first-step", "bistiff.simulate.ideal.x_simulate__*", r"if sol\.t\.size >=? [23]:",
     _FIRST_STEP),
    ("first-step", "bistiff.simulate.stick_slip.*piece__*", r"if sol\.t\.size >=? [34]:",
     _FIRST_STEP),
    ("integration-method", "bistiff.simulate.*", r"solve_ivp\((?!.*method=)",
     "DOP853 dropped for scipy's default RK45 at the same rtol/atol: the same solution within those tolerances "
     "(the simulators' tests compare to closed forms at 1e-9 to 1e-12 and still pass), only slower"),
    ("event-direction", "bistiff.simulate.stick_slip.*guards__*", r"_guard\(.*, [+-]2\)",
     "an event direction of +-2 for +-1: scipy uses only its sign"),
    ("guard-tolerance-sign", "bistiff.simulate.stick_slip.*guards__*", r"ev\.cap\(tt\)\[j\] \+ tol",
     "the release threshold of a sticking clutch moves from M + 1e-9 Nm to M - 1e-9 Nm: the release moves by "
     "2e-9 Nm / (d|zeta|/dt), below the event location's tolerance"),
    ("touch-search", "bistiff.simulate.stick_slip.*missed_touch__*", r"linspace\(|v\[1:-1\] <?=? ?v|"
     r"method=(None|\"BOUNDED\")|minimize_scalar\(f, bounds=\(tt\[k - 1\], tt\[k \+ 1\]\), options",
     "how the local-minimum search of missed_touch samples the dense output (samples per step, plateaus, extra "
     "candidates) or scipy's bounded minimiser's name (chosen anyway when bounds are given, case-insensitive): "
     "any search that brackets a touch finds the same zero, located by brentq; extra candidates only cost time"),
    ("dtype", "bistiff.simulate.*", r"np\.asarray\((x0|value), (None)?\)|np\.zeros\(self\.n2, (None)?\)",
     "the dtype dropped where the values are made float at once (Controls, the first CasADi call) or only used "
     "as truth values (the armed flags)"),
    ("recorder-grid", "bistiff.simulate.recorder.*Recorderǁadd__*", r"grid = np\.arange\(",
     "the index range of the output grid in a piece: the samples are then cut to [t, t_stop] and made unique, so "
     "any range that covers the piece gives the same samples"),
    ("memo", "bistiff.simulate.stick_slip.*Evaluatorǁ*", r"self\._key = None|self\._cap_t, self\._cap = |"
     r"self\._(key|val|cap_t|cap): [^=]+= (None|\"\")$",
     "the memo of the last evaluation (or capacity) not kept: the same values are computed again, only slower"),
    ("root-tolerance", "bistiff.simulate.stick_slip.*missed_touch__*", r"t_j = brentq\(f, tt\[k - 1\], float\(m\.x\)",
     "brentq's tolerances (1e-15 s and 4 eps) loosened to its defaults or 5 eps: the missed touch is still located "
     "to 2e-12 s or better, below every event-time tolerance downstream (1e-10 s in the tests)"),
    ("falsy-strict", "bistiff.*", r"check_number\(.*strict=None|_number\(.*strict=None",
     "strict=None for strict=False in a bound check: both falsy (the default is strict=True)"),
    ("falsy-path", "bistiff.experiments.config.*", r"_(table|str|number)\((data|None), (\"\w+\", )?None\b|"
     r"_number\(None, ",
     "None for the empty table path or owner \"\": both falsy, so the key is named without a prefix either way"),
    ("close-match-count", "bistiff.experiments.config.*", r"get_close_matches\(\w+, \w+, (n=2)?\)",
     "more close matches asked of difflib: it returns the best first, and only the first is used"),
    ("bsa-u-free", "bistiff.simulate.*", r"(total_energy|self\._energy|F)\(x, (None\b|\))|\(xx, None, cc|"
     r"settle\([^,]+, x, None|"
     r"try_stick\([^,]+, x, None",
     "the BSA's energy and its clutch torques do not depend on the motor velocity u (it enters only dtheta/dt = u; "
     "the ideal simulator evaluates energies at switches, which only the BSA has): "
     "tests/physics/test_friction_model.py::test_energy_and_clutch_torques_do_not_depend_on_u proves it "
     "symbolically"),
]


_F = "bistiff.simulate.stick_slip.xǁStickSlipǁ"  # the friction simulator's state machine
ARGUED: dict[str, str] = {  # single survivors, by name, argued equivalent
    "bistiff.simulate.ideal.x_simulate__mutmut_30": "t0 is in the set of breaks already",
    "bistiff.simulate.ideal.x_simulate__mutmut_31": "t_end is in the set of breaks already",
    "bistiff.simulate.ideal.x_simulate__mutmut_33": "a switch at t_end adds t_end, in the set already",
    _F + "release__mutmut_10":
        "zeta_j is never 0 at a release (it needs |zeta_j| > M_j + torque_tol > 0), so the fallback is never taken",
    _F + "release__mutmut_11": "None is falsy like False (the armed flag)",
    "bistiff.params.xǁVsaParamsǁ__post_init____mutmut_5": "strict=None for strict=False: both falsy",
    "bistiff.model.chain.x_inverse_dynamics__mutmut_17": "the sign of the angular rate in the Newton-Euler recursion: "
        "it enters only as w^2 (the angular acceleration is accumulated separately)",
    "bistiff.model.chain.x_inverse_dynamics__mutmut_50": "tau = [SX(1)] * n: every entry is overwritten by the "
        "backward pass",
    "bistiff.model.chain.x_inverse_dynamics__mutmut_57": "f_next = SX.zeros(2, 2): only its entries 0 and 1, both "
        "zero, are read before it is replaced",
    "bistiff.model.chain.xǁChainǁ__init____mutmut_3": "nothing reads Chain.n",
    "bistiff.hybrid.constrained.x_null_basis__mutmut_20": "a pivot of exactly 1e-12 does not occur in the small "
        "integer matrices the model builds",
    "bistiff.hybrid.constrained.xǁConstraintǁ_solve_free__mutmut_8": "SX.zeros(n, ) for SX.zeros(n, 1): the same "
        "column",
    "bistiff.model.functions.x_sx_function__mutmut_12": "common-subexpression elimination off: the same values, "
        "evaluated with repeated subexpressions",
    "bistiff.params.xǁChainParamsǁ__post_init____mutmut_12": "rebuilding a link that already carries its label gives "
        "an equal link",
    "bistiff.experiments.config.x__limits__mutmut_21": "the default of _per_joint is used only when the key is "
        "missing, and it is called only for a key given as a list",
    "bistiff.experiments.config.x__limits__mutmut_29": "as x__limits__mutmut_21",
    "bistiff.experiments.config.x_load__mutmut_10": "1e6 / 1000001 prints as 1 MB as well",
    "bistiff.experiments.config.x_load__mutmut_12": "the locale's encoding for utf-8: the same on the supported "
        "(UTF-8) locales; a file that is not UTF-8 is refused either way",
    "bistiff.simulate.inputs.x_write_controls_csv__mutmut_23": "str(v) for repr(v) of a float: the same digits in "
        "Python 3",
    "bistiff.simulate.inputs.xǁScheduleǁof__mutmut_4": "a mode name passed through unparsed: Schedule parses it",
    "bistiff.simulate.inputs.x_load_controls_csv__mutmut_102": "a boundary gap of exactly 1e-12 s: a set of measure "
        "zero",
    "bistiff.simulate.inputs.x_load_controls_csv__mutmut_2": "as bistiff.experiments.config.x_load__mutmut_12",
    "bistiff.simulate.inputs.x_load_controls_csv__mutmut_4": "as bistiff.experiments.config.x_load__mutmut_12",
    "bistiff.params.xǁChainParamsǁ__post_init____mutmut_34": "owner None for '': both falsy, so the label is the "
        "bare name",
    _F + "engage__mutmut_15": "|g| exactly v_tol at an engagement: a set of measure zero",
    _F + "start__mutmut_11": "|g0| exactly v_tol at the start: a set of measure zero (a start at rest has g0 = 0)",
    _F + "start__mutmut_22": "|g0| exactly v_tol at the start: a set of measure zero",
    _F + "settle__mutmut_30": "a torque exactly M + torque_tol: a set of measure zero",
    _F + "start__mutmut_19": "the slip sign of a clutch open at the start with g0 = 0 exactly: it is set again before "
        "any use, at its engagement (the sign of its slip, or it sticks)",
    _F + "piece__mutmut_170": "the message of an internal-bug branch (a guard tag that does not exist): no input "
        "reaches it",
    _F + "guards__mutmut_49":
        "s/g for s g in an armed slip's zero-crossing guard: its sign changes where g does (through a pole), and "
        "the event search converges to g = 0 either way",
    _F + "guards__mutmut_75":
        "no direction for -1 on the unarmed slip's lower guard: s g + v_tol starts at v_tol > 0, so its first "
        "crossing is downward either way",
    _F + "missed_touch__mutmut_8": "no candidate clutch (js empty) or a single sample: either way there is no interior "
        "local minimum to search",
    _F + "missed_touch__mutmut_77": "a bracket one sample wider on the left for the minimiser: the samples fall to "
        "the local minimum, so the wider bracket holds the same minimum",
    _F + "missed_touch__mutmut_106": "brentq's bracket one sample wider on the left: f stays > 0 there (an earlier "
        "zero would have been found first), so it holds the same first zero",
    _F + "missed_touch__mutmut_86": "a local minimum of exactly 0.0: a touch at zero, a set of measure zero",
    _F + "missed_touch__mutmut_89": "skipping a minimum whose right neighbour is <= 0 too: that is a crossing the "
        "zero-crossing guard sees, at the same time",
    _F + "missed_touch__mutmut_90": "skipping when the sample two before is <= 0: an earlier crossing, which the guard "
        "or an earlier candidate has found first",
    _F + "missed_touch__mutmut_91": "f(tt[k - 1]) exactly 0.0: a set of measure zero",
    _F + "missed_touch__mutmut_114": "t_j equal to the best so far: the same instant",
    _F + "piece__mutmut_69": "solve_ivp stops at the first terminal event; every guard is terminal, so t_events holds "
        "one time and the choice among the fired guards is unique",
    _F + "piece__mutmut_71": "as piece__mutmut_69", _F + "piece__mutmut_72": "as piece__mutmut_69",
    _F + "try_stick__mutmut_50": "the reverse event's energy_jump=0.0 omitted: Event's default is 0.0",
    "bistiff.simulate.ideal.x__trajectory__mutmut_21": "None assigned into a boolean array is False",
    "bistiff.simulate.recorder.xǁRecorderǁtrajectory__mutmut_73": "None assigned into a boolean array is False",
    "bistiff.params.xǁClutchParamsǁ__post_init____mutmut_27": "strict=None for strict=False: both falsy",
    "bistiff.params.xǁClutchParamsǁ__post_init____mutmut_47": "strict=None for strict=False: both falsy",
    "bistiff.hybrid.constrained.x_eliminate__mutmut_1": "a constraint matrix always has 2n > 0 columns: the test "
        "on shape[1] == 0 is never true, like shape[0] == 0 is only for the unconstrained stage, which then takes "
        "the general path with an empty C and gets the same solve",
    "bistiff.hybrid.constrained.x_impulsive_reset__mutmut_9": "as x_eliminate__mutmut_14: an empty multiplier "
        "0 x 2 for 0 x 1",
    "bistiff.hybrid.constrained.xǁConstraintǁof__mutmut_7": "the constraint basis is computed in floats whatever "
        "the input type (the model's matrices are of small integers)",
    "bistiff.hybrid.constrained.xǁConstraintǁof__mutmut_9": "as xǁConstraintǁof__mutmut_7",
    "bistiff.hybrid.constrained.xǁConstraintǁof__mutmut_11": "reshape(-2, ...) for reshape(-1, ...): numpy takes any "
        "negative size as 'the rest'",
    "bistiff.hybrid.constrained.xǁConstraintǁof__mutmut_13": "np.shape(C)[+1] for [-1]: C is two-dimensional",
    "bistiff.hybrid.constrained.x_eliminate__mutmut_14": "the multiplier of a stage without constraints as a 0 x 2 "
        "instead of 0 x 1 matrix: no entries either way, and no caller reads its shape",
    "bistiff.actuators.friction.xǁFrictionModelǁ__init____mutmut_17": "the gap row of joint i is row i of a mode's "
        "constraint matrix, which depends only on joint i's clutch: the other joints' clutches do not matter",
    "bistiff.actuators.friction.xǁFrictionModelǁproject__mutmut_5": "a stick set has bits only below 2n: a range of 3n "
        "finds the same ones",
    "bistiff.actuators.bsa.xǁBsaSystemǁ_build_flow__mutmut_34": "the tag only names the CasADi functions",
    "bistiff.simulate.fast.xǁFastFunctionǁ__init____mutmut_1": "the attribute is not read: the buffer keeps its own "
        "reference to the Function (CasADi's FunctionBuffer holds a Function)",
    "bistiff.simulate.common.x_columns_for__mutmut_65": "reshape(-2, n) for reshape(-1, n): numpy takes any negative "
        "size as 'the rest'",
    "bistiff.analysis.power.x_split_work__mutmut_22": "a zero-length sample interval adds zero area either way",
    "bistiff.analysis.power.x_split_work__mutmut_38":
        "pa + pb = 0 with pa pb >= 0 means pa = pb = 0: a zero area, added to either sum",
    "bistiff.actuators.friction.xǁFrictionModelǁ_build__mutmut_59":
        "with every clutch sticking (D empty) the dot product over no slipping clutch is 0 as well",
}


def classify(name: str, diff: str) -> str | None:
    """The equivalence class of a survivor from its diff, or None (open)."""
    import fnmatch

    added = [ln[1:] for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    removed = [ln[1:] for ln in diff.splitlines() if ln.startswith("-") and not ln.startswith("---")]
    if name in ARGUED:
        return "argued"
    hunk = [ln[1:] for ln in diff.splitlines() if ln[:1] in " +" and ln[:3] != "+++"]  # context and the mutant
    for cls, glob, regex, _ in EQUIVALENT:
        if not fnmatch.fnmatch(name, glob):
            continue
        if cls == "casadi-name":  # only a string changed, in a call that builds a CasADi symbol or function
            if _only_strings_changed(removed, added) and any(re.search(regex, ln) for ln in hunk):
                return cls
        elif any(re.search(regex, ln) for ln in added + (removed if cls == "first-step" else [])):
            return cls
    return None


def _only_strings_changed(removed: list[str], added: list[str]) -> bool:
    """Whether the mutation changed nothing but the contents of string literals."""
    blank = lambda lines: [re.sub(r'"[^"]*"', '""', ln) for ln in lines]  # noqa: E731
    return bool(added) and blank(removed) == blank(added) and removed != added


def diff_of(work: Path, name: str) -> str:
    """A mutant's diff (cached under work/survivors: ``mutmut show`` takes a second each)."""
    f = work / "survivors" / (name + ".diff")
    if not f.exists():
        f.parent.mkdir(exist_ok=True)
        f.write_text(subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=work, capture_output=True,
                                    text=True).stdout)
    return f.read_text()


def report(merge: list[Path]) -> dict:
    """score.json, score.md and survivors.md in WORK from mutmut's results there, updated by the copies in
    ``merge`` in order (a later run of a mutant, e.g. with newer tests, replaces the earlier result)."""
    status: dict[str, str] = {}
    where: dict[str, Path] = {}
    for work in [WORK, *merge]:
        for name, st in statuses(work).items():
            if st != "not checked" or name not in status:
                status[name], where[name] = st, work
    diffs = {name: diff_of(where[name], name) for name, st in sorted(status.items()) if st == "survived"}
    classes = {name: classify(name, d) for name, d in diffs.items()}
    per: dict[str, Counter] = defaultdict(Counter)
    for name, st in status.items():
        per[module_of(name)][st] += 1
        if classes.get(name):
            per[module_of(name)]["equivalent"] += 1
    rows: list[dict] = []
    total: Counter = Counter()
    for module, c in sorted(per.items()):
        total.update(c)
        rows.append({"module": module, **c, **_scores(c)})
    summary = {"modules": rows, "total": dict(total), **_scores(total),
               "merged": [{"path": str(m), "git_revision": _commit_of(m)} for m in merge],
               "equivalent_classes": {cls: why for cls, _, _, why in EQUIVALENT}, "argued": ARGUED,
               "classes": dict(Counter(k or "open" for k in classes.values())),
               "tests": TESTS,
               "provenance": {"git_revision": _commit_of(WORK), "date": time.strftime("%Y-%m-%d")}}
    (WORK / "score.json").write_text(json.dumps(summary, indent=2) + "\n")
    lines = score_table(summary)
    (WORK / "score.md").write_text("\n".join(lines) + "\n")
    surv = ["# Surviving mutants", ""]
    for name in sorted(diffs):
        body = [ln for ln in diffs[name].splitlines() if ln[:1] in "+-" and ln[:3] not in ("+++", "---")]
        surv += [f"## {name}: {classes[name] or 'open'}", "", "```diff", *body, "```", ""]
    (WORK / "survivors.md").write_text("\n".join(surv))
    print("\n".join(lines))
    return summary


def _commit_of(work: Path) -> str:
    """The commit a copy was made from (``prepare`` writes it)."""
    f = work / "COMMIT"
    return f.read_text().strip() if f.exists() else "unknown"


def score_table(d: dict) -> list[str]:
    """The per-module table of a score.json (score.md, and docs/testing.md through tools/docs/numbers.py)."""
    lines = ["| module | killed | survived | of them equivalent | timeout | no tests | not checked | score | "
             "without the equivalent | and timeouts as killed |", "|---|---|---|---|---|---|---|---|---|---|"]
    pct = lambda v: "–" if v is None else f"{100 * v:.1f} %"  # noqa: E731
    for r in [*d["modules"], {"module": "all", **d["total"], **{k: d[k] for k in _scores(Counter())}}]:
        name = r["module"].removeprefix("bistiff.").replace(".", "/") + ".py" if r["module"] != "all" else "all"
        lines.append(f"| {name} | {r.get('killed', 0)} | {r.get('survived', 0)} | {r.get('equivalent', 0)} | "
                     f"{r.get('timeout', 0)} | {r.get('no tests', 0)} | {r.get('not checked', 0)} | "
                     f"{pct(r['score'])} | {pct(r['score_without_equivalent'])} | {pct(r['with_timeouts'])} |")
    return lines


def classes_table(d: dict) -> list[str]:
    """The survivors by class (an equivalence class, ``argued`` one by one, or ``open``) with the argument."""
    why = {**d["equivalent_classes"], "argued": "listed in `ARGUED` (tools/mutate.py), each with its reason",
           "open": "none: a test must kill it"}
    cells = {cls: why.get(cls, "").replace("|", "\\|") for cls in d["classes"]}  # a bar would split the cell
    ranked = sorted(d["classes"].items(), key=lambda kv: (-kv[1], kv[0]))
    return ["| class | survivors | argument |", "|---|---|---|", *(f"| `{c}` | {n} | {cells[c]} |" for c, n in ranked)]


def _scores(c: Counter) -> dict:
    """killed / (killed + survived + timeout); the same without the argued-equivalent survivors; and counting
    timeouts as killed (a mutant that makes a test hang fails CI, but mutmut's time estimate leaves out fixtures,
    so a timeout is not proof)."""
    tested = c["killed"] + c["survived"] + c["timeout"]
    real = tested - c["equivalent"]
    return {"score": c["killed"] / tested if tested else None,
            "score_without_equivalent": c["killed"] / real if real else None,
            "with_timeouts": (c["killed"] + c["timeout"]) / real if real else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", help="glob of modules to mutate (default: all of MODULES)")
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--work", type=Path, default=WORK, help="the copy to mutate in (default build/mutate)")
    ap.add_argument("--report", action="store_true", help="only write the report of the run in --work")
    ap.add_argument("--merge", action="append", type=Path, default=[], metavar="DIR",
                    help="update the report with the results of other copies (later runs replace earlier ones)")
    ap.add_argument("--mutants", nargs="+", default=[], metavar="NAME",
                    help="run only these mutants (names or globs, as mutmut prints them): e.g. an earlier run's "
                         "open survivors, again with newer tests")
    args = ap.parse_args()
    set_work(args.work.resolve())
    if shutil.which("git") is None:
        sys.exit("make mutate needs git (it copies the committed tree)")
    if not args.report:
        prepare(args.only or MODULES)
        subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(args.max_children),
                        *args.mutants], cwd=WORK)
    report([m.resolve() for m in args.merge])
    print(f"survivors with their diffs and classes: {WORK / 'survivors.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

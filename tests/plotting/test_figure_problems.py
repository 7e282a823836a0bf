"""The figure reader (``plotting.style.figure_problems``) finds what issue 34 found by eye, and the figures
it found it in are fixed: each rule fails on a figure made to break it; conftest runs it on every figure the
tests write."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from bistiff.plotting.style import figure_problems


def _plot(title="a title", xlabel="time [s]", ylabel="speed [m/s]", legend=None, **kw):
    fig = Figure(figsize=(5, 3), layout="constrained")
    ax = fig.subplots()
    x = np.linspace(0, 1, 30)
    ax.plot(x, x ** 2, label="data")
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if legend:
        ax.legend(loc=legend)
    return fig, ax


def test_a_good_figure_reads_well():
    fig, _ = _plot(legend="upper left")
    assert figure_problems(fig) == []


@pytest.mark.parametrize("kw, found", [
    ({"title": ""}, "no title"),
    ({"xlabel": "mass error"}, "x axis label 'mass error' has no unit in brackets"),
    ({"ylabel": ""}, "y axis has no label"),
    ({"legend": "lower right"}, "legend covers data"),  # the curve x^2 ends in the lower... upper right
])
def test_each_rule_finds_its_defect(kw, found):
    if kw.get("legend") == "lower right":
        kw = {"legend": "upper left"}
        fig, ax = _plot(**kw)
        ax.plot(np.linspace(0, 0.3, 20), np.full(20, 0.95), label="over the legend")
        ax.legend(loc="upper left")
    else:
        fig, _ = _plot(**kw)
    problems = figure_problems(fig)
    assert any(found in p for p in problems), problems


def test_counts_need_integer_ticks_and_legends_need_data():
    fig = Figure(figsize=(5, 3), layout="constrained")
    ax = fig.subplots()
    ax.hist([1.0, 2.0], bins=4)
    ax.plot([10.0, 11.0], [0.5, 0.5], label="outside the view")
    ax.set_xlim(0, 3)
    ax.set_title("t")
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("number of samples")
    ax.legend(loc="upper center")
    problems = figure_problems(fig)
    assert any("counts but has fractional ticks" in p for p in problems), problems
    assert any("legend entry 'outside the view' has nothing drawn in the axes" in p for p in problems), problems


def test_overlapping_and_clipped_texts_are_found():
    fig, ax = _plot()
    ax.text(0.5, 0.5, "one", transform=ax.transAxes)
    ax.text(0.5, 0.5, "two", transform=ax.transAxes)
    fig.suptitle("a title far too long for a figure of five inches, which runs over both of its edges at once")
    problems = figure_problems(fig)
    assert any("texts overlap" in p for p in problems), problems
    assert any("runs over the figure's edge" in p for p in problems), problems


def test_the_pareto_front_goes_through_the_optimum():
    """A front of bounded optima with the unbounded one off it was drawn as a chord the optimum lay above."""
    from bistiff.plotting.design import fig_pareto

    pts = [{"front": "clutch_torque", "peak": p, "v_tcp": v, "ipopt_status": "Solve_Succeeded"}
           for p, v in ((5.0, 1.17), (17.0, 2.6), (60.0, 3.97))]
    optimum = {"v_tcp": 3.10, "peaks": {"brake_torque": [30.0, 12.0], "coupling_torque": [20.0, 3.0]}}
    fig = fig_pareto(pts, optimum)
    front = fig.axes[0].lines[0]
    assert (30.0, 3.10) in {tuple(p) for p in np.asarray(front.get_xydata())}
    assert front.get_label() == "front (4 points)"
    assert figure_problems(fig) == []


def test_the_actuator_map_says_which_series_it_cannot_show():
    from bistiff.plotting.design import SERIES_STYLE, fig_actuator_map

    points = []
    for name in SERIES_STYLE:
        for t_f in (0.1, 0.2):
            points.append({"actuator": name, "task": "max_speed", "t_f": t_f, "value": 1.0 + t_f})
            reached = name in ("vsa", "sea_designed") and t_f == 0.2 or name == "rigid"
            points.append({"actuator": name, "task": "min_effort", "t_f": t_f, "value": 0.2 if reached else None})
    fig = fig_actuator_map(points, 3.0)
    title = fig.axes[2].get_title().replace("\n", " ")
    assert "out of reach at every $t_f$: BSA, paper's sequence; BSA, best sequence (<= 2 stages); SEA, fixed K" \
        in title
    assert "reached only from $t_f$ = 0.2 s: SEA, co-optimised K; VSA" in title
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [v[0] for v in SERIES_STYLE.values()]
    assert figure_problems(fig) == []


def test_the_one_factor_axes_carry_units():
    from bistiff.plotting.robustness import fig_one_factor

    rows = [{"factor": f, "controller": "open_loop", "error": e, "v_tcp": 3.0 + e}
            for f, errs in (("mass", (-0.1, 0.1)), ("motor_lag", (0.005, 0.01))) for e in errs]
    fig = fig_one_factor(rows, 3.1)
    labels = [ax.get_xlabel() for ax in fig.axes if ax.get_visible()]
    assert labels == ["link mass error [%]", "motor lag [ms]"]
    assert list(fig.axes[1].lines[0].get_xdata()) == pytest.approx([5.0, 10.0])
    assert "95 % of the nominal plan" in [t.get_text() for t in fig.legends[0].get_texts()]
    assert figure_problems(fig) == []


def test_the_robustness_figures_draw_and_name_every_controller():
    """The MPC's rows are drawn and named as the other controllers' are (its one-factor sweep was computed but
    not drawn, and its histogram was titled by its key)."""
    from bistiff.control.steps import NAMES
    from bistiff.plotting.robustness import fig_histograms, fig_one_factor

    rows = [{"factor": "mass", "controller": c, "error": e, "v_tcp": 3.0 + e + 0.01 * i}
            for i, c in enumerate(NAMES) for e in (-0.1, 0.1)]
    fig = fig_one_factor(rows, 3.1)
    assert [line.get_label() for line in fig.axes[0].lines][:len(NAMES)] == list(NAMES.values())
    assert set(NAMES.values()) <= {t.get_text() for t in fig.legends[0].get_texts()}
    assert figure_problems(fig) == []
    speeds = {c: np.linspace(2.9, 3.1, 5) for c in (*NAMES, "oracle")}
    fig = fig_histograms(speeds, 3.1)
    assert [ax.get_title() for ax in fig.axes][:len(speeds)] == [*NAMES.values(),
                                                                 "re-planned on the true plant (bound)"]
    assert figure_problems(fig) == []


def test_the_discovery_figure_draws_every_replay_and_marks_the_papers_sequence():
    from matplotlib.colors import to_hex

    from bistiff.plotting.discover import PAPER_COLOUR, fig_sequences
    from bistiff.simulate.trajectory import Trajectory

    t = np.linspace(0.0, 0.2, 21)
    replays = [(label, Trajectory(t=t, columns={"v_tcp": v * t / 0.2}, mode=(None,) * t.size, segments=(), events=()))
               for label, v in (("SEA-DEC → DEC-SEA (paper)", 3.1), ("SEA-SEA", 2.5))]
    top = [{"effective_sequence": ["SEA-DEC", "DEC-SEA"], "v_tcp": 3.1}, {"effective_sequence": ["SEA-SEA"],
                                                                          "v_tcp": 2.5}]
    fig = fig_sequences(replays, top, ("SEA-DEC", "DEC-SEA"), 0.2)
    lines, bars = fig.axes[0].lines, fig.axes[1].patches
    assert [line.get_label() for line in lines] == ["SEA-DEC → DEC-SEA (paper): 3.100 m/s", "SEA-SEA: 2.500 m/s"]
    assert [to_hex(b.get_facecolor()) for b in bars][0] == PAPER_COLOUR and len(bars) == 2
    assert figure_problems(fig) == []


def test_the_launch_still_is_for_papers(tmp_path):
    """animation_launch.png was a 320 x 320 frame of the GIF; now 300 dpi, and a vector PDF beside it."""
    from PIL import Image

    import bistiff as b
    from bistiff.engine.motion import animate

    t = np.linspace(0, 0.2, 21)
    cols = {"t": t, "q1": t, "q2": 2 * t, "v_tcp": t * 10}
    written = animate(cols, ["SEA-DEC"] * 21, b.paper_chain(), tmp_path / "m", title="m")
    png = Image.open(written["launch_png"])
    assert png.size == (1200, 1200) and round(png.info["dpi"][0]) == 300
    assert written["launch_pdf"].read_bytes()[:5] == b"%PDF-"

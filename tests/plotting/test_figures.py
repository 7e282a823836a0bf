"""Figures that read well at any size (issue 16): on 1-, 2- and 3-link runs no two texts of a figure overlap
(tick labels, titles, legends, value labels; computed from the rendered figure), at full and at 60 % size;
every switching time in a multi-stage title; Fig. 14 as the automaton with the transitions taken."""


import pytest

from bistiff.experiments.config import load, loads
from bistiff.ocp import solve
from bistiff.plotting.figures import fig_bsa, fig_power, fig_sketch, fig_vsa, fig_work
from bistiff.plotting.style import text_overlaps
from bistiff.simulate import simulate
from tests.helpers.paths import ROOT

ROOT = ROOT

THREE_STAGES = """
[[links]]
mass = 3.0
length = 0.3
inertia = 0.025
[[links]]
mass = 2.0
length = 0.25
inertia = 0.012
[[links]]
mass = 1.0
length = 0.2
inertia = 0.004
[actuator]
kind = "bsa"
stiffness = [120.0, 80.0, 40.0]
[problem]
t_f = 0.3
modes = ["SEA-SEA-DEC", "SEA-DEC-SEA", "DEC-SEA-SEA"]
[method]
intervals = [8, 6, 6]
"""


def _run(exp):
    system = exp.system()
    res = solve(exp.problem(system), exp.method, exp.ipopt)
    return system, res, simulate(system, res.x0, res.controls(), res.schedule(), samples_per_interval=6)


@pytest.fixture(scope="module", params=["one", "two", "three"])
def bsa_run(request):
    text = {"one": (ROOT / "examples" / "one_link_bsa.toml").read_text(),
            "two": (ROOT / "src/bistiff/experiments/configs/sim1.toml").read_text(),
            "three": THREE_STAGES}[request.param]
    text = text.replace("intervals = [40, 20]", "intervals = [10, 5]")
    return (request.param, *_run(loads(text)))


def _readable(fig, name):
    for scale in (1.0, 0.6):
        w, h = fig.get_size_inches()
        fig.set_size_inches(w * scale, h * scale)
        clashes = text_overlaps(fig)
        assert not clashes, f"{name} at {scale:.0%}: overlapping texts {clashes[:4]}"
        fig.set_size_inches(w, h)


def test_bsa_figures_have_no_overlapping_text(bsa_run):
    label, system, res, tr = bsa_run
    _readable(fig_bsa(res, tr, system), f"fig_bsa ({label})")
    _readable(fig_power({"BSA": tr}, system.n), f"fig_power ({label})")
    _readable(fig_sketch({"BSA": (tr, system)}), f"fig_sketch ({label})")
    from bistiff.analysis.power import work_summary

    work = fig_work({"BSA": work_summary(tr, system.n).to_dict()}, system.n)
    _readable(work, f"fig_work ({label})")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(work)
    canvas.draw()
    ax = work.axes[0]
    for t in ax.texts:  # Fig. 10's value labels inside the frame, not on it
        box = t.get_window_extent(canvas.get_renderer())
        assert ax.bbox.y0 <= box.y0 and box.y1 <= ax.bbox.y1, t.get_text()


def test_a_multi_stage_title_gives_every_switch(bsa_run):
    label, system, res, tr = bsa_run
    title = fig_bsa(res, tr, system)._suptitle.get_text()
    for t in res.switch_times:
        assert f"{t:.4f}" in title
    if label == "three":
        assert len(res.switch_times) == 2


def test_vsa_and_simulation_1_pair_figures():
    exp = load(ROOT / "src/bistiff/experiments/configs/sim1-vsa.toml").with_intervals(20)
    system, res, tr = _run(exp)
    _readable(fig_vsa(res, tr, system), "fig_vsa")
    _readable(fig_power({"BSA": tr, "VSA": tr}, system.n), "fig_power (pair)")


def test_friction_figures_read_well_and_fig14_is_the_automaton():
    from bistiff.paper.sim3 import Sim3Config, run
    from bistiff.plotting.friction import fig_friction, fig_transition_graph

    res = run(Sim3Config(sweep=False, plan_torques=()), progress=lambda _m: None)
    _readable(fig_friction(res.friction, res.ideal), "fig13")
    _readable(fig_friction(res.friction), "fig13 without the ideal run")
    f14 = fig_transition_graph(res.friction)
    _readable(f14, "fig14")
    texts = [t.get_text() for t in f14.axes[0].texts]
    assert sum("mode" in t for t in texts) == 9  # every mode of Table II is a node
    taken = [t for t in texts if t[:1].isdigit() and t.endswith(" s")]
    segs = res.friction.segments
    changes = sum(a.mode != b.mode for a, b in zip(segs[:-1], segs[1:], strict=True))
    assert len(taken) == changes and changes >= 2  # every transition taken is drawn, numbered
    # and the capacity is drawn both ways: +M_j and -M_j for each clutch
    f13 = fig_friction(res.friction)
    lines = f13.axes[3].get_lines()
    assert len(lines) == 3 * len(res.friction.meta["clutches"])

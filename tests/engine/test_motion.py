"""Animations (issue 16): what `run` writes, the re-render from the states CSV, the clutch colours from the
ideal modes and from the friction model's stick sets, the frame count and the launch frame."""

import json

import numpy as np
import pytest
from PIL import Image

import bistiff as b
from bistiff.cli import main
from bistiff.engine.motion import animate, find_ffmpeg, read_states
from bistiff.plotting.animate import COLOURS, clutch_states
from tests.helpers.runs import coarse_urdf_run


@pytest.fixture(scope="module")
def urdf_run(tmp_path_factory):
    return coarse_urdf_run(tmp_path_factory, "anim")[0]


def test_run_on_the_urdf_example_writes_an_animation(urdf_run):
    gif = Image.open(urdf_run / "animation.gif")
    assert gif.n_frames == 101  # 0.2 s, ten times slower, at 50 frames a second (both ends)
    assert gif.info["duration"] == 20
    launch = np.asarray(Image.open(urdf_run / "animation_launch.png").convert("RGB"))
    assert launch.std() > 5  # not blank
    manifest = json.loads((urdf_run / "animations.json").read_text())["animations"]
    assert manifest[0]["states"] == "states.csv" and manifest[0]["chain"]["links"][1]["mass"] == 4.6
    if find_ffmpeg():
        assert (urdf_run / "animation.mp4").stat().st_size > 1000
    assert not list(urdf_run.glob("*.part"))


def test_the_launch_frame_shows_the_clutch_colours_at_the_joints(urdf_run):
    """At t_f the mode is DEC-SEA: the base joint's clutch brakes (red), the elbow's couples (green); the
    pixels at the drawn joint positions have those colours."""
    cols, modes = read_states(urdf_run / "states.csv")
    assert modes[-1] == "DEC-SEA"
    assert clutch_states(cols, modes, 2, len(modes) - 1) == ["braked", "coupled"]
    img = np.asarray(Image.open(urdf_run / "animation_launch.png").convert("RGB")).astype(float)
    want = {c: np.array([int(COLOURS[c][i:i + 2], 16) for i in (1, 3, 5)], float) for c in ("braked", "coupled")}
    for colour, target in want.items():
        near = np.linalg.norm(img - target, axis=2) < 30
        assert near.sum() > 40, colour  # a joint's disc of that colour


def test_animate_rerenders_from_the_states_csv(urdf_run, capsys):
    before = (urdf_run / "animation.gif").read_bytes()
    (urdf_run / "animation.gif").unlink()
    assert main(["animate", str(urdf_run)]) == 0
    said = capsys.readouterr().out.strip().splitlines()
    assert "animation.gif" in said[0] and "animation_launch.pdf" in said[0]
    assert said[-1] == f"summary: {urdf_run / 'animations.json'}"  # issue 34, item 4
    assert (urdf_run / "animation.gif").read_bytes() == before  # the same frames, from the CSV
    assert main(["animate", str(urdf_run), "--fps", "10"]) == 0
    assert Image.open(urdf_run / "animation.gif").n_frames == 21


def test_animate_refusals(tmp_path, capsys):
    assert main(["animate", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.strip() == f"bistiff: error: {tmp_path / 'none'}: no such folder"
    (tmp_path / "a.csv").write_text("t\n")
    assert main(["animate", str(tmp_path / "a.csv")]) == 2
    assert capsys.readouterr().err.strip() == f"bistiff: error: {tmp_path / 'a.csv'}: is a file, not a folder"
    assert main(["animate", str(tmp_path)]) == 2
    assert "no animations.json" in capsys.readouterr().err
    assert main(["animate", str(tmp_path), "--fps", "0"]) == 2
    assert capsys.readouterr().err.strip() == "bistiff: error: --fps = 0: must be an integer in 1..240"


def test_friction_clutch_states_include_slipping():
    """Simulation 3's friction replay: the brake slips before the launch (its spring holds more than 30 Nm),
    so some sample is 'slipping'; the start is the plan's first mode, SEA-DEC."""
    from bistiff.paper.sim3 import Sim3Config, run

    res = run(Sim3Config(sweep=False, plan_torques=()), progress=lambda _m: None)
    tr = res.friction
    cols = {k: np.asarray(v) for k, v in tr.columns.items()}
    cols["t"] = tr.t
    states = [tuple(clutch_states(cols, [], 2, k)) for k in range(tr.t.size)]
    assert states[0] == ("coupled", "braked")
    assert any("slipping" in s for s in states)


def test_three_link_chain_animates(tmp_path):
    chain = b.ChainParams(links=tuple(b.LinkParams(mass=1.0, length=0.3, inertia=0.01) for _ in range(3)))
    t = np.linspace(0, 0.1, 30)
    cols = {"t": t, **{f"q{j + 1}": np.sin(10 * t + j) for j in range(3)}, "v_tcp": t,
            **{f"theta{j + 1}": 0.1 * t for j in range(3)}, **{f"psi{j + 1}": 0 * t for j in range(3)}}
    files = animate(cols, ["SEA-DEC-SEA"] * t.size, chain, tmp_path / "three", fps=20, slowdown=5)
    assert Image.open(files["gif"]).n_frames == 11
    with pytest.raises(ValueError, match="the states need t and q1..q3"):
        animate({"t": t, "q1": t}, [], chain, tmp_path / "bad")

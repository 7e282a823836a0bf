"""Motion files: the animations of a motion written as files, and the states CSVs they are drawn from.

``animate`` renders a motion's frames (``bistiff.plotting.animate.frames``) and writes ``STEM.gif`` always
(pillow), ``STEM.mp4`` when an ffmpeg is found (the PATH's or the imageio-ffmpeg wheel's), and
``STEM_launch.png`` (300 dpi) and ``STEM_launch.pdf`` (vector), the launch instant, for papers; each file
atomically. ``write_animations``
animates a folder's motions and lists them in ``animations.json``, from which ``rerender`` (``bistiff
animate DIR``) draws them again.
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from bistiff.engine.io import write_json
from bistiff.files import atomic
from bistiff.model.spatial import SpatialChainParams, SpatialJoint, SpatialLink
from bistiff.params import ChainParams, LinkParams
from bistiff.plotting.animate import MAX_FRAMES, Frames, frame_plan, frames, still

__all__ = ["animate", "read_states", "write_frames", "write_animations", "rerender", "find_ffmpeg", "MANIFEST"]

MANIFEST = "animations.json"
LAUNCH_DPI = 300  # the launch still, for papers (also as a vector PDF)
SECONDS_PER_FRAME = 0.02  # rendering and encoding one 320 x 320 frame (measured: 101 frames in about 1.6 s)


def read_states(path: str | Path) -> tuple[dict[str, np.ndarray], list[str]]:
    """A states CSV (``states.csv``, ``*_states.csv``) as columns of floats and the mode column."""
    with Path(path).open(newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{path}: no samples")
    modes = [r.get("mode", "") for r in rows]
    cols: dict[str, np.ndarray] = {}
    for key in rows[0]:
        if key == "mode":
            continue
        try:
            cols[key] = np.array([float(r[key]) for r in rows])
        except ValueError:
            continue  # a text column
    return cols, modes


def animate(cols: Mapping[str, np.ndarray], modes: Sequence[str], chain: ChainParams | SpatialChainParams,
            stem: str | Path, **options: Any) -> dict[str, Path]:
    """Write STEM.gif, STEM_launch.png and (with ffmpeg) STEM.mp4 of a motion; returns the paths written.

    ``options``: those of ``plotting.animate.frames`` (fps, slowdown, spring_scale, title, size, dpi).
    """
    stem = Path(stem)
    return write_frames(frames(cols, modes, chain, name=stem.name, **options), stem,
                        _still(cols, modes, chain, stem.name, options))


def _still(cols, modes, chain: ChainParams | SpatialChainParams, name: str, options: Mapping[str, Any]):
    """The launch instant as a figure (the options the still shares with the frames)."""
    shared = {k: options[k] for k in ("spring_scale", "title", "size") if k in options}
    return still(cols, modes, chain, name=name, **shared)


def write_frames(fr: Frames, stem: Path, launch=None) -> dict[str, Path]:
    """The frames as STEM.gif and (with ffmpeg) STEM.mp4, the launch as STEM_launch.png; each atomically.

    ``launch``: the launch instant as a figure (``plotting.animate.still``), written at LAUNCH_DPI and as
    STEM_launch.pdf (vector), for papers; without it, the launch frame of the animation.
    """
    from PIL import Image

    images, fps = fr.images, fr.fps
    written: dict[str, Path] = {}
    launch_png = stem.with_name(stem.name + "_launch.png")
    with atomic(launch_png) as tmp:
        if launch is None:
            Image.fromarray(images[fr.launch]).save(tmp, format="PNG")
        else:
            launch.savefig(tmp, format="png", dpi=LAUNCH_DPI)
    written["launch_png"] = launch_png
    if launch is not None:
        launch_pdf = launch_png.with_suffix(".pdf")
        with atomic(launch_pdf) as tmp:
            launch.savefig(tmp, format="pdf")
        written["launch_pdf"] = launch_pdf
    gif = stem.with_suffix(".gif")
    quantized = [Image.fromarray(im).quantize(colors=64, method=Image.Quantize.FASTOCTREE) for im in images]
    with atomic(gif) as tmp:
        quantized[0].save(tmp, format="GIF", save_all=True, append_images=quantized[1:],
                          duration=int(round(1000 / fps)), loop=0, optimize=False)
    written["gif"] = gif
    ffmpeg = find_ffmpeg()
    if ffmpeg:
        mp4 = stem.with_suffix(".mp4")
        h, w = images[0].shape[:2]
        h2, w2 = h - h % 2, w - w % 2
        try:
            with atomic(mp4) as tmp:
                proc = subprocess.run([ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
                                       "-s", f"{w2}x{h2}", "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", "-f",
                                       "mp4", str(tmp)],
                                      input=b"".join(im[:h2, :w2].tobytes() for im in images), capture_output=True)
                if proc.returncode != 0:
                    raise _EncoderFailed
            written["mp4"] = mp4
        except _EncoderFailed:
            pass  # no video: the GIF and the PNG stand
    return written


class _EncoderFailed(Exception):
    """ffmpeg did not encode the video (its file is not kept)."""


def find_ffmpeg() -> str | None:
    """An ffmpeg executable: the PATH's, else the imageio-ffmpeg wheel's (a static build), else None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:
        return None


def write_animations(folder: str | Path, entries: Sequence[tuple[str, str, ChainParams | SpatialChainParams, str]], *,
                     progress: Callable[[str], None] | None = None, **options: Any) -> list[dict]:
    """Animate each (stem, states CSV, chain, title) of ``folder`` and record them in ``animations.json``.

    The manifest (the states file, the chain, the title, the frames drawn and their slowdown) is what
    ``bistiff animate DIR`` re-renders from. The states are read back from the CSV just written, so a
    re-render draws exactly what the run drew. ``progress`` gets the estimate of each animation before it is
    drawn (frames, and the slowdown raised to keep within ``MAX_FRAMES``) and its frame count as it goes.
    """
    folder = Path(folder)
    done = []
    for stem, states, chain, title in entries:
        cols, modes = read_states(folder / states)
        if progress is not None:
            t = cols["t"]
            n, drawn, asked = frame_plan(float(t[-1] - t[0]), options.get("fps", 50), options.get("slowdown", 10.0))
            capped = f" (of {asked} asked: at most {MAX_FRAMES}, so x{drawn:.3g} slower)" if asked > n else ""
            progress(f"animate: {stem}: {n} frames{capped}, about {n * SECONDS_PER_FRAME:.0f} s")
        fr = frames(cols, modes, chain, name=stem, title=title, progress=_frame_progress(progress, stem), **options)
        files = write_frames(fr, folder / stem, _still(cols, modes, chain, stem, {"title": title, **options}))
        done.append({"stem": stem, "states": states, "title": title, "chain": asdict(chain),
                     "files": sorted(p.name for p in files.values()), "frames": len(fr.images),
                     "slowdown": fr.slowdown, "requested_frames": fr.requested})
    write_json(folder / MANIFEST, {"animations": done})
    return done


def _frame_progress(progress: Callable[[str], None] | None, stem: str) -> Callable[[int, int], None] | None:
    if progress is None:
        return None
    say = progress
    return lambda done, total: say(f"animate: {stem}: {done}/{total} frames")


def chain_of(c: dict) -> ChainParams | SpatialChainParams:
    """The chain an ``animations.json`` entry records (``asdict`` of a planar or a spatial chain)."""
    if "joints" in c:
        return SpatialChainParams(
            joints=tuple(SpatialJoint(name=j["name"], xyz=tuple(j["xyz"]), rpy=tuple(j["rpy"]), axis=tuple(j["axis"]))
                         for j in c["joints"]),
            links=tuple(SpatialLink(name=lk["name"], mass=lk["mass"], com=tuple(lk["com"]),
                                    inertia=tuple(tuple(r) for r in lk["inertia"]))  # type: ignore[arg-type]
                        for lk in c["links"]),
            **{k: tuple(c[k]) for k in ("tcp_xyz", "tcp_rpy", "gravity", "names", "lower", "upper", "velocity",
                                        "effort") if k in c})
    return ChainParams(links=tuple(LinkParams(**{k: v for k, v in lk.items() if k != "label"}) for lk in c["links"]),
                       gravity=c["gravity"])


def rerender(folder: str | Path, **options: Any) -> list[dict]:
    """Re-render every animation a folder's ``animations.json`` lists (``bistiff animate DIR``)."""
    folder = Path(folder)
    path = folder / MANIFEST
    if not path.is_file():
        raise ValueError(f"{folder}: no {MANIFEST} (run, simulate, reproduce and discover write one beside their "
                         "states CSVs)")
    entries = []
    for e in json.loads(path.read_text())["animations"]:
        chain = chain_of(e["chain"])
        if not (folder / e["states"]).is_file():
            raise ValueError(f"{folder / e['states']}: missing (listed in {MANIFEST})")
        entries.append((e["stem"], e["states"], chain, e["title"]))
    return write_animations(folder, entries, **options)

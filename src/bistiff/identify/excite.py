"""``bistiff excite``: the commands a user should record, chosen for what they tell about the free parameters.

Candidates are multisines of the motor velocity commands (``FREQUENCIES``, random phases per motor, scaled to
``AMPLITUDE`` of the motor bound so they stay inside it) with a clutch schedule that visits every mode of the
robot (each joint coupled and braked) at candidate-drawn switch times. Each candidate is played on the
experiment's model (the nominal values; a free motor lag and latency at their starts), and the Fisher
information of the free parameters it would give is computed from the same sensitivities the fit uses
(``bistiff.identify.fit.information``, the initial state marginalised), with the table's noise levels (else
bistiff's defaults). The candidate with the largest log-determinant of the scaled information is written, with
each free parameter's predicted standard error.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bistiff.engine.io import save_figure, staged_dir, write_json
from bistiff.engine.provenance import provenance
from bistiff.experiments.experiment import Experiment
from bistiff.hybrid.modes import Clutch, Mode
from bistiff.identify.fit import information, start_state
from bistiff.identify.model import ParameterSet, Predictor, substeps_for
from bistiff.identify.recording import Recording
from bistiff.identify.spec import identify_spec

__all__ = ["ExciteOptions", "excite", "FREQUENCIES", "AMPLITUDE"]

FREQUENCIES = (0.7, 1.3, 2.3, 3.7, 5.9)  # Hz, the multisine's components
AMPLITUDE = 0.9  # of the motor bound, the multisine's peak


@dataclass(frozen=True)
class ExciteOptions:
    """The recording to plan: its length, rate, how many candidates, the seed, the channels the robot has."""

    duration: float = 4.0  # s
    rate: float = 1000.0  # Hz
    candidates: int = 8
    seed: int = 0
    channels: tuple[str, ...] = ("q", "theta")


def _candidate(rng: np.random.Generator, t: np.ndarray, n: int, bound: float, duration: float) -> tuple:
    phases = rng.uniform(0, 2 * np.pi, (n, len(FREQUENCIES)))
    u = np.column_stack([sum(np.sin(2 * np.pi * f * t + phases[i, j]) for j, f in enumerate(FREQUENCIES))
                         for i in range(n)])
    u *= AMPLITUDE * bound / np.abs(u).max(axis=0)
    modes = [Mode(tuple(c)) for c in itertools.product((Clutch.SEA, Clutch.DEC), repeat=n)]
    order = [modes[0], *(modes[1 + int(i)] for i in rng.permutation(len(modes) - 1)), modes[0]]
    cuts = np.sort(rng.uniform(0.1, 0.9, len(order) - 1)) * duration
    schedule = [(0.0, order[0]), *zip(cuts.tolist(), order[1:], strict=True)]
    return u, schedule


def _recording(system, u: np.ndarray, t: np.ndarray, schedule: list, opts: ExciteOptions) -> Recording:
    """The candidate played on the model (``synthetic.play``): a noiseless recording of the robot's channels."""
    from bistiff.identify.synthetic import Noise, play

    modes = tuple([m for tc, m in schedule if tc <= tk + 1e-12][-1] for tk in t)
    commands = Recording(name="excitation.csv", t=t, modes=modes, u=u, measured={})
    channels = tuple(f"{ch}{i + 1}" for ch in opts.channels for i in range(system.n))
    return play(system, commands, Noise(0.0, np.random.default_rng(0)), channels=channels)


def excite(exp: Experiment, out: Path, options: ExciteOptions | None = None,
           progress: Callable[[str], None] = print) -> dict:
    """Plan the excitation of ``exp``'s ``[identify]`` free parameters into ``out`` (module docstring)."""
    from bistiff.identify.recording import write_recording
    from bistiff.identify.run import START_NOISE
    from bistiff.plotting.identify import fig_excitation

    opts = options or ExciteOptions()
    spec, system = identify_spec(exp), exp.bsa_system()
    rng = np.random.default_rng(opts.seed)
    t = np.arange(0.0, opts.duration + 0.5 / opts.rate, 1.0 / opts.rate)
    bound = float(system.input_bounds()[1][0])
    noise = {**START_NOISE, **spec.noise}
    best, rows = None, []
    for c in range(opts.candidates):
        u, schedule = _candidate(rng, t, system.n, bound, opts.duration)
        rec = _recording(system, u, t, schedule, opts)
        params = ParameterSet(system, list(spec.free), spec.known, substeps=substeps_for([rec]),
                              compiled=spec.compiles)
        p = params.start()
        pred = Predictor(params, rec)
        weights = [np.array([1.0 / noise[ch.rstrip("0123456789")] for ch in pred.channels])]
        cov, info = information(params, p, [pred], [start_state(pred, 0, params, p)], weights)
        sign, logdet = np.linalg.slogdet(info)
        score = float(logdet) if sign > 0 else float("-inf")
        rows.append({"candidate": c, "log_det": score})
        progress(f"excite: candidate {c + 1}/{opts.candidates}: log det of the scaled information {score:.2f}")
        if best is None or score > best[0]:
            std = {q.name: float(np.sqrt(max(cov[i, i], 0.0))) * (q.nominal if q.relative else 1.0)
                   for i, q in enumerate(params.free)}
            best = (score, c, rec, std)
    score, chosen, rec, std = best  # type: ignore[misc]
    summary = {"chosen": chosen, "log_det": score, "candidates": rows, "predicted_std": std,
               "duration": opts.duration, "rate": opts.rate, "channels": list(opts.channels), "noise": noise,
               "frequencies": list(FREQUENCIES), "amplitude": AMPLITUDE, "provenance": provenance(0.0)}
    with staged_dir(Path(out)) as d:
        write_recording(rec, d / "excitation.csv", commands_only=True)
        save_figure(fig_excitation(rec), d / "fig_excitation")
        write_json(d / "excitation.json", summary)
    return summary

"""The MPC's rows of ``bistiff robustness`` (``bistiff.control.mpc``): its runs on a sample, its steps' summary."""

from __future__ import annotations

from dataclasses import replace

from bistiff.control.closed_loop import Loop
from bistiff.control.plant_loop import Disturbance
from bistiff.robustness.planned import Planned, planned, sample_clutch
from bistiff.robustness.spec import Sample, robustness_spec

__all__ = ["mpc_rows", "mpc_summary", "compile_ahead"]


def mpc_rows(row: dict, p: Planned, *, disturbance: Disturbance, plant, drawn: Sample | None, model,
             fields: dict) -> None:
    """The MPC (``bistiff.control.mpc``) on the plant, and with ``model`` on its friction clutches.

    Rows ``mpc`` and ``mpc_friction`` with the steps' statistics; every step's time and status in
    ``row["mpc_steps"]``.
    """
    from bistiff.control.mpc import run_mpc, run_mpc_friction, step_statistics
    from bistiff.errors import IntegrationError

    exp, plan, ref = p.experiment, p.mpc_plan, p.reference
    replanner = p.replanner()
    loop = Loop(disturbance=disturbance, plant=plant, lead=robustness_spec(exp).lead())
    runs = [("mpc", lambda: run_mpc(replanner, plan, ref, loop))]
    if model is not None:
        fr = p.friction
        clutch = sample_clutch(fr.clutch, drawn)
        runs.append(("mpc_friction", lambda: run_mpc_friction(
            replanner, plan, ref, clutch, replace(loop, advance=fr.advance, samples=0), model=model)))
    for name, go in runs:
        try:
            tr = go()
        except IntegrationError:
            row["rows"].append({**fields, "controller": name, "v_tcp": None, "switched_at": None})
            continue
        st = step_statistics(tr.meta["mpc"])
        row["rows"].append({**fields, "controller": name, "v_tcp": tr.final("v_tcp"),
                            "switched_at": tr.meta["switched_at"][0] if tr.meta["switched_at"] else None,
                            "mpc_steps": st["steps"], "mpc_step_failures": st["step_failures"],
                            "mpc_step_ms_max": st["step_solve_ms"]["max"]})
        row.setdefault("mpc_steps", {}).setdefault(name, []).extend(
            {"seconds": s["seconds"], "iterations": s["iterations"], "accepted": s["accepted"], "solver": s["solver"],
             "applied_at": s["applied_at"], "feedback_seconds": s.get("feedback_seconds")}
            for s in tr.meta["mpc"])


def mpc_summary(chunks: list[dict]) -> dict:
    """Per MPC row kind (``mpc``, ``mpc_friction``): every step of every sample's statistics."""
    from bistiff.control.mpc import step_statistics

    steps: dict[str, list] = {}
    for c in chunks:
        for name, st in c.get("mpc_steps", {}).items():
            steps.setdefault(name, []).extend(st)
    return {name: step_statistics(st) for name, st in steps.items()}


def compile_ahead(data: dict, progress=None) -> None:
    """The MPC's compiled functions made in this process before any case runs.

    The collocation's KKT functions with ``mpc_compiled``, the shooting blocks by default. The workers then load them
    from ``bistiff.nlp.compiled``'s cache instead of compiling them in a case (one worker compiling, the others
    waiting on its lock, and no word of it); ``progress`` says so.
    """
    import time

    from bistiff.control.mpc import MpcController
    from bistiff.nlp.compiled import cache_dir
    p = planned(data)
    what = "real-time iteration's blocks" if robustness_spec(p.experiment).mpc_solver == "shooting" else \
        "KKT functions"
    if progress:
        progress(f"robustness: compiling the MPC's {what} (once per machine, kept in {cache_dir()}) ...")
    t = time.perf_counter()
    MpcController(p.replanner(), p.mpc_plan, p.reference)
    if progress:
        progress(f"robustness: the MPC's {what} ready ({time.perf_counter() - t:.0f} s)")

"""Simulation 1 (Section III-C): maximise the end-link velocity at t_f = 0.2 s, BSA vs VSA.

BSA: two stages SEA-DEC then DEC-SEA, stage durations free. VSA: one stage, K_i in [0, 100] Nm/rad,
|dK_i| <= 650 Nm/(rad s), the initial stiffness a decision variable. The optimal controls are replayed in
the event-driven simulator; energies, power flow and work are computed from the replay.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import bistiff as b
from bistiff.analysis.power import WorkSummary, work_summary
from bistiff.experiments.describe import ASSUMPTIONS
from bistiff.experiments.io import save_figure, staged_dir, write_json
from bistiff.experiments.provenance import provenance
from bistiff.ocp import Collocation, IpoptOptions, MaxTcpSpeed, OcpProblem, OcpResult, solve
from bistiff.params import as_dict
from bistiff.simulate import simulate
from bistiff.simulate.trajectory import Trajectory

__all__ = ["Sim1Config", "ActuatorRun", "Sim1Result", "run", "write", "PAPER"]

PAPER = {"bsa_v_tcp": 2.99, "vsa_v_tcp": 2.97, "T_p": 0.157, "bsa_energy": 10.16, "vsa_energy": 9.92}


@dataclass(frozen=True, kw_only=True)
class Sim1Config:
    t_f: float = 0.2  # s
    stiffness: float = 100.0  # Nm/rad, BSA spring (assumed; not printed)
    gravity: float = 9.81  # m/s^2
    modes: tuple[str, ...] = ("SEA-DEC", "DEC-SEA")
    bsa_intervals: tuple[int, ...] = (40, 20)
    vsa_intervals: int = 60
    refinement: bool = True  # grid-refinement table
    sensitivity: bool = True  # v_TCP and T_p over K and gravity
    sensitivity_stiffness: tuple[float, ...] = (60.0, 80.0, 100.0, 120.0)
    ipopt: IpoptOptions = field(default_factory=IpoptOptions)

    @classmethod
    def quick(cls) -> Sim1Config:
        return cls(bsa_intervals=(12, 6), vsa_intervals=16, refinement=False, sensitivity=False)


@dataclass(frozen=True)
class ActuatorRun:
    system: b.System
    result: OcpResult
    replay: Trajectory
    work: WorkSummary

    def summary(self) -> dict:
        r = self.result
        out = {
            "v_tcp": r.v_tcp, "replay_v_tcp": self.replay.final("v_tcp"),
            "replay_rel_error": abs(self.replay.final("v_tcp") - r.v_tcp) / r.v_tcp,
            "ipopt_status": r.status, "iterations": r.iterations, "solve_seconds": r.solve_seconds,
            **self.work.to_dict(),
            "intervals": [s.N for s in r.stages], "strategy": list(r.history),
        }
        if r.stages[0].mode is not None:
            out["mode_sequence"] = list(r.mode_sequence)
            out["switch_times"] = list(r.switch_times)
            out["durations"] = list(r.durations)
        return out


@dataclass(frozen=True)
class Sim1Result:
    config: Sim1Config
    bsa: ActuatorRun
    vsa: ActuatorRun
    refinement: list[dict]
    sensitivity: list[dict]
    wall_seconds: float


def bsa_system(cfg: Sim1Config, *, stiffness: float | None = None, gravity: float | None = None) -> b.BsaSystem:
    return b.BsaSystem(b.paper_chain(gravity=cfg.gravity if gravity is None else gravity),
                       b.paper_bsa(stiffness=cfg.stiffness if stiffness is None else stiffness))


def vsa_system(cfg: Sim1Config) -> b.VsaSystem:
    return b.VsaSystem(b.paper_chain(gravity=cfg.gravity), b.paper_vsa())


def solve_actuator(system: b.System, cfg: Sim1Config, intervals, *, throw: bool = True) -> ActuatorRun:
    modes = cfg.modes if system.hybrid else (None,)
    problem = OcpProblem(system=system, t_f=cfg.t_f, objective=MaxTcpSpeed(), modes=modes)
    res = solve(problem, Collocation(degree=3, scheme="legendre", intervals=intervals), cfg.ipopt, throw=throw)
    return replay(system, res)


def replay(system: b.System, res: OcpResult) -> ActuatorRun:
    tr = simulate(system, res.x0, res.controls(), res.schedule(), samples_per_interval=10)
    return ActuatorRun(system=system, result=res, replay=tr, work=work_summary(tr, system.n))


def _refinement(system, cfg: Sim1Config, base, progress) -> list[dict]:
    rows, prev = [], None
    for level in (1, 2, 4, 8):
        ivs = tuple(n * level for n in base) if isinstance(base, tuple) else base * level
        r = solve_actuator(system, cfg, ivs, throw=False).result
        row = {"actuator": system.kind, "intervals": list(ivs) if isinstance(ivs, tuple) else [ivs],
               "v_tcp": r.v_tcp, "T_p": r.switch_times[0] if r.switch_times else None,
               "ipopt_status": r.status, "iterations": r.iterations, "solve_seconds": r.solve_seconds,
               "rel_change": None if prev is None else abs(r.v_tcp - prev) / prev}
        rows.append(row)
        prev = r.v_tcp
        progress(f"  refinement {system.kind} {row['intervals']}: v_tcp = {r.v_tcp:.5f} m/s ({r.status})")
    return rows


def run(cfg: Sim1Config | None = None, progress: Callable[[str], None] = print) -> Sim1Result:
    cfg = Sim1Config() if cfg is None else cfg
    t0 = time.perf_counter()
    progress("sim1: BSA, maximise v_TCP (free switching time) ...")
    bsa = solve_actuator(bsa_system(cfg), cfg, cfg.bsa_intervals)
    progress(f"sim1: BSA v_TCP = {bsa.result.v_tcp:.4f} m/s, T_p = {bsa.result.switch_times[0]:.4f} s, "
             f"{bsa.result.status}, {bsa.result.iterations} iterations, {bsa.result.solve_seconds:.2f} s")
    progress("sim1: VSA, maximise v_TCP ...")
    vsa = solve_actuator(vsa_system(cfg), cfg, cfg.vsa_intervals)
    progress(f"sim1: VSA v_TCP = {vsa.result.v_tcp:.4f} m/s, {vsa.result.status}, "
             f"{vsa.result.iterations} iterations, {vsa.result.solve_seconds:.2f} s")
    refinement: list[dict] = []
    if cfg.refinement:
        progress("sim1: grid refinement ...")
        base_b = tuple(max(1, n // 4) for n in cfg.bsa_intervals)
        refinement += _refinement(bsa.system, cfg, base_b, progress)
        refinement += _refinement(vsa.system, cfg, max(1, cfg.vsa_intervals // 4), progress)
    sensitivity: list[dict] = []
    if cfg.sensitivity:
        progress("sim1: sensitivity of the BSA optimum to K and gravity ...")
        for g in (cfg.gravity, 0.0):
            for k in cfg.sensitivity_stiffness:
                r = solve_actuator(bsa_system(cfg, stiffness=k, gravity=g), cfg, cfg.bsa_intervals, throw=False).result
                sensitivity.append({"stiffness": k, "gravity": g, "v_tcp": r.v_tcp, "T_p": r.switch_times[0],
                                    "ipopt_status": r.status})
                progress(f"  K = {k:g} Nm/rad, g = {g:g}: v_tcp = {r.v_tcp:.4f} m/s, T_p = {r.switch_times[0]:.4f} s")
    return Sim1Result(config=cfg, bsa=bsa, vsa=vsa, refinement=refinement, sensitivity=sensitivity,
                      wall_seconds=time.perf_counter() - t0)


def parameters(cfg: Sim1Config) -> dict:
    return {
        "config": {k: v for k, v in asdict(cfg).items() if k != "ipopt"},
        "ipopt": {k: v for k, v in cfg.ipopt.as_dict().items()},
        "chain": as_dict(b.paper_chain(gravity=cfg.gravity)),
        "bsa": as_dict(b.paper_bsa(stiffness=cfg.stiffness)),
        "vsa": as_dict(b.paper_vsa()),
        "collocation": {"degree": 3, "scheme": "legendre"},
        "assumptions": ASSUMPTIONS,
    }


def summary(res: Sim1Result) -> dict:
    vsa = res.vsa.summary()
    vsa["k0"] = [float(res.vsa.result.x0[2 + i]) for i in range(res.vsa.system.n)]
    return {"bsa": res.bsa.summary(), "vsa": vsa, "paper": PAPER, "refinement": res.refinement,
            "sensitivity": res.sensitivity, "parameters": parameters(res.config),
            "provenance": provenance(res.wall_seconds)}


def write(res: Sim1Result, out: Path) -> Path:
    """Write DIR/sim1/: summary.json, controls and states CSVs, figures 7-11 (PNG and PDF)."""
    from bistiff.plotting.figures import fig_bsa, fig_power, fig_sketch, fig_vsa, fig_work

    final = Path(out) / "sim1"
    with staged_dir(final) as d:
        write_json(d / "summary.json", summary(res))
        res.bsa.result.write_controls_csv(d / "bsa_controls.csv")
        res.vsa.result.write_controls_csv(d / "vsa_controls.csv")
        res.bsa.replay.to_csv(d / "bsa_states.csv")
        res.vsa.replay.to_csv(d / "vsa_states.csv")
        n = res.bsa.system.n
        save_figure(fig_bsa(res.bsa.result, res.bsa.replay, res.bsa.system), d / "fig7_bsa")
        save_figure(fig_vsa(res.vsa.result, res.vsa.replay, res.vsa.system), d / "fig8_vsa")
        save_figure(fig_power({"BSA": res.bsa.replay, "VSA": res.vsa.replay}, n), d / "fig9_power")
        save_figure(fig_work({"BSA": res.bsa.work.to_dict(), "VSA": res.vsa.work.to_dict()}, n), d / "fig10_work")
        save_figure(fig_sketch({"BSA": (res.bsa.replay, res.bsa.system), "VSA": (res.vsa.replay, res.vsa.system)}),
                    d / "fig11_sketch")
    return final

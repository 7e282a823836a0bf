"""``bistiff identify``: fit the ``[identify]`` table's free parameters, judge them, write the contract's files.

``identify(exp, out)`` reads the recordings, fits (``bistiff.identify.fit``: the noise of each channel not given
is estimated from a first fit's residuals and the fit repeated with it), analyses identifiability, simulates the
held-out recordings with the identified and the nominal values, and writes into ``out``:
``identification.json`` (status, estimates, std, ci95, correlation, identifiability, residuals, validation,
noise, seconds; ``replan``: the plan on the identified plant against the nominal plan, both judged there),
``identified.toml`` (the experiment with the identified values, its motor lag and clutch latency) and the figures
``fig_validation_<recording>`` (measured against simulated, and the residuals).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np

from bistiff.engine.io import save_figure, staged_dir, write_json
from bistiff.engine.provenance import provenance
from bistiff.errors import ConfigError
from bistiff.experiments.experiment import Experiment
from bistiff.identify.fit import NULL, Fit, FitOptions, fit, simulate_recording
from bistiff.identify.model import FAMILIES, TIMES, ParameterSet, Predictor, substeps_for
from bistiff.identify.recording import Recording
from bistiff.identify.spec import IdentifySpec, identify_spec
from bistiff.identify.toml_out import identified_toml

__all__ = ["identify", "START_NOISE", "identifiability"]

WINDOW = 250  # samples a held-out recording's initial state is fitted on
START_NOISE = {"q": 1e-3, "theta": 1e-3, "psi": 1e-3, "dq": 1e-2, "dtheta": 1e-2, "dpsi": 1e-2, "tau_spring": 0.1}
Z95 = 1.959963984540054


def _family(channel: str) -> str:
    return channel.rstrip("0123456789")


def _estimated_noise(f: Fit, preds: list[Predictor], given: dict[str, float]) -> dict[str, float]:
    """Each channel family's noise: given, else the RMS of the first fit's residuals over every recording."""
    sq: dict[str, list[float]] = {}
    for i, pred in enumerate(preds):
        sim = simulate_recording(pred, f.p, f.x0[i])
        for j, c in enumerate(pred.channels):
            sq.setdefault(_family(c), []).extend(((sim[:, j] - pred.y[:, j]) ** 2).tolist())
    return {fam: given.get(fam, float(np.sqrt(np.mean(v))) or START_NOISE[fam]) for fam, v in sq.items()}


def identifiability(f: Fit) -> dict:
    """The scaled Jacobian's singular values, the combinations the data cannot separate and those it can."""
    names = f.params.names
    vals, vecs = np.linalg.eigh(f.information)
    top = max(vals.max(initial=0.0), 1e-300)
    unidentified, ratios = [], []
    for lam, v in zip(vals, vecs.T, strict=True):
        if lam > NULL * top:
            continue
        v = v / np.abs(v).max()
        involved = [(nm, float(c)) for nm, c in zip(names, v, strict=True) if abs(c) > 0.05]
        families = sorted({nm.rstrip("0123456789") for nm, _ in involved})
        why = ("scaling all of them by one factor leaves the motion unchanged (the motors are velocity-commanded; "
               "gravity, the inertias and the springs scale together): their absolute values need one of them "
               "known or a torque channel") if {"mass", "stiffness"} <= set(families) else \
            "the recordings do not excite this combination"
        unidentified.append({"combination": dict(involved), "singular_value": float(np.sqrt(max(lam, 0.0))),
                             "why": why})
        values, pos = f.params.values(f.p), {q: i for i, q in enumerate(names)}
        ref = involved[0][0]
        for nm, _ in involved[1:]:
            a = np.zeros(len(names))  # d log(p_nm / p_ref) / d unknowns (the ratio is orthogonal to the null)
            a[pos[nm]] = 1 / (1 + f.p[pos[nm]]) if f.params.by_name[nm].relative else 1 / values[nm]
            a[pos[ref]] -= 1 / (1 + f.p[pos[ref]]) if f.params.by_name[ref].relative else 1 / values[ref]
            ratio = values[nm] / values[ref]
            ratios.append({"ratio": f"{nm}/{ref}", "value": ratio,
                           "std": ratio * float(np.sqrt(max(a @ f.covariance @ a, 0.0)))})
    return {"singular_values": np.sqrt(np.clip(vals, 0.0, None))[::-1].tolist(),
            "rank_deficient": bool(unidentified), "unidentified": unidentified, "identified_combinations": ratios}


def _rmse(sim: np.ndarray, meas: np.ndarray, channels: list[str]) -> dict[str, dict[str, float | None]]:
    out: dict[str, dict[str, float | None]] = {}
    for j, c in enumerate(channels):
        err = sim[:, j] - meas[:, j]
        if not np.all(np.isfinite(err)) or np.abs(err).max() > 1e6:  # the open-loop simulation diverged
            out[c] = {"rmse": None, "nrmse": None, "diverged": True}
            continue
        rmse = float(np.sqrt(np.mean(err ** 2)))
        span = float(np.ptp(meas[:, j]))
        out[c] = {"rmse": rmse, "nrmse": rmse / span if span > 0 else None}
    return out


def _initial_state(params: ParameterSet, p: np.ndarray, rec: Recording, noise: dict) -> np.ndarray:
    """A held-out recording's initial state: fitted to its first ``WINDOW`` samples, the parameters held."""
    values = params.values(p)
    held = ParameterSet(params.system, [], {**params.fixed, **{q.name: values[q.name] for q in params.free}},
                        substeps=params.maps.substeps, compiled=params.maps.compiled)
    k = min(rec.samples, WINDOW)
    head = replace(rec, t=rec.t[:k], modes=rec.modes[:k], u=rec.u[:k],
                   measured={c: v[:k] for c, v in rec.measured.items()})
    z0 = fit(held, [head], sigma=noise, bounds={}, options=FitOptions(segment=k)).x0[0]
    return z0 if held.maps.nz == params.maps.nz else z0[:params.maps.nz]


def _validation(params: ParameterSet, f: Fit, recs: list[Recording], out: Path, noise: dict,
                declared: dict[str, float]) -> dict:
    """Each held-out recording simulated with the identified and the nominal values; its figure written.

    The nominal model: the experiment's values, its motor lag and clutch latency (``declared``; else none).
    """
    from bistiff.plotting.identify import fig_validation

    free = [q.name for q in params.free if q.family != "motor_lag" and q.name not in declared]
    plain = ParameterSet(params.system, free, dict(declared), substeps=params.maps.substeps,
                         compiled=params.maps.compiled)
    zero = np.zeros(len(plain.free))
    result = {}
    for rec in recs:
        pred, base = Predictor(params, rec), Predictor(plain, rec)
        sims = {"identified": simulate_recording(pred, f.p, _initial_state(params, f.p, rec, noise)),
                "nominal": simulate_recording(base, zero, _initial_state(plain, zero, rec, noise))}
        errs = {k: _rmse(v, pred.y, pred.channels) for k, v in sims.items()}
        result[rec.name] = {c: {k: errs[k][c] for k in sims} for c in pred.channels}
        save_figure(fig_validation(rec, pred.channels, pred.y, sims), out / f"fig_validation_{Path(rec.name).stem}")
    return result


def _per_name(params: ParameterSet, per: Mapping[str, object]) -> dict[str, object]:
    """Single names (mass1, mass2) grouped as the contract's shapes: a list per link or joint, else a number."""
    out: dict[str, object] = {}
    for nm, v in per.items():
        base = nm.rstrip("0123456789")
        if base in FAMILIES and nm != base:
            out.setdefault(base, [None] * params.model.n)
            out[base][int(nm[len(base):]) - 1] = v  # type: ignore[index]
        else:
            out[nm] = v
    return out


def _fit(spec: IdentifySpec, params: ParameterSet, recs: list[Recording], progress) -> tuple[Fit, dict]:
    opts = FitOptions(segment=spec.segment, max_iter=spec.max_iter)
    bounds = {q.name: spec.bounds_of(q.name, q.nominal) for q in params.free}
    noise = {**START_NOISE, **spec.noise}
    f = fit(params, recs, sigma=noise, bounds=bounds, options=opts)
    progress(f"identify: first fit {f.status} in {f.iterations} iterations ({f.seconds:.1f} s)")
    if set(spec.noise) >= {_family(c) for p in (Predictor(params, r) for r in recs) for c in p.channels}:
        return f, noise
    noise = {**noise, **_estimated_noise(f, [Predictor(params, r) for r in recs], spec.noise)}
    f2 = fit(params, recs, sigma=noise, bounds=bounds, options=opts, p0=f.p)
    f2.seconds += f.seconds
    progress(f"identify: with the estimated noise {f2.status} in {f2.iterations} iterations")
    return f2, noise


def identify(exp: Experiment, out: Path, progress: Callable[[str], None] = print) -> dict:
    """Run the identification of ``exp``'s ``[identify]`` table into ``out`` (module docstring); the summary."""
    spec = identify_spec(exp)
    system = exp.bsa_system()
    recs = [spec.read(p, system.n) for p in spec.recordings]
    vals = [spec.read(p, system.n) for p in spec.validate]
    declared = {k: float(getattr(exp, k)) for k in TIMES if getattr(exp, k) > 0 and k not in spec.free}
    fixed = {**declared, **spec.known}  # the experiment's [actuator] motor_lag and clutch_latency, unless given
    lag = spec.bounds_of("motor_lag", 0.0)[0] if "motor_lag" in spec.free else fixed.get("motor_lag")
    params = ParameterSet(system, list(spec.free), fixed, substeps=substeps_for(recs + vals, lag or None),
                          compiled=spec.compiles)
    rows = sum(r.samples * len(Predictor(params, r).channels) for r in recs)
    if rows <= len(params.free):
        raise ConfigError(f"identify: {rows} measured values for {len(params.free)} free parameters: record more")
    t0 = time.perf_counter()
    f, noise = _fit(spec, params, recs, progress)
    with staged_dir(Path(out)) as d:  # nothing half-written: the folder appears when complete
        summary = _write(d, exp, spec, f, (recs, vals), noise, t0, declared)
        summary["replan"] = _replan(d, exp, progress)
        write_json(d / "identification.json", json.loads(json.dumps(summary, allow_nan=False)))
        return summary


def _replan(d: Path, exp: Experiment, progress: Callable[[str], None]) -> dict:
    """The plan on the identified plant against the nominal plan, both judged there (``bistiff.identify.replan``)."""
    from bistiff.errors import SolveFailed
    from bistiff.experiments.config import load
    from bistiff.identify.replan import replan

    t0 = time.perf_counter()
    try:
        out = replan(load(d / "identified.toml"), exp, progress)
    except SolveFailed as exc:
        return {"status": f"not planned: Ipopt {exc.status}"}
    progress(f"identify: the nominal plan keeps {out['nominal_keeps']:.2%} of the identified plan's speed on the "
             "identified plant")
    return {"status": "planned", **out, "seconds": time.perf_counter() - t0}


def _write(d: Path, exp: Experiment, spec: IdentifySpec, f: Fit, recordings: tuple[list[Recording], ...],
           noise: dict, t0: float, declared: dict[str, float]) -> dict:
    """The files of ``identify`` (module docstring) into the staged folder ``d``; the summary."""
    params, (recs, vals) = f.params, recordings
    ident = identifiability(f)
    hidden = {nm for u in ident["unidentified"] for nm in u["combination"]}
    values = params.values(f.p)
    std = {q.name: float(np.sqrt(max(f.covariance[i, i], 0.0))) * (q.nominal if q.relative else 1.0)
           for i, q in enumerate(params.free)}
    est = {nm: (None if nm in hidden else values[nm]) for nm in params.names}
    sd = {nm: (None if nm in hidden else std[nm]) for nm in params.names}
    ci = {nm: (None if nm in hidden else [values[nm] - Z95 * std[nm], values[nm] + Z95 * std[nm]])
          for nm in params.names}
    dg = np.sqrt(np.clip(np.diag(f.covariance), 1e-300, None))
    corr = f.covariance / np.outer(dg, dg)
    validation = _validation(params, f, vals, d, noise, declared)
    status = f.status if not f.at_bound else f"bound ({', '.join(f.at_bound)} on its bound)"
    summary = {"status": status, "iterations": f.iterations, "cost": f.cost,
               "estimates": _per_name(params, est), "std": _per_name(params, sd), "ci95": _per_name(params, ci),
               "correlation": {"names": params.names,
                               "matrix": [[None if (a in hidden or b in hidden) else float(corr[i, j])
                                           for j, b in enumerate(params.names)] for i, a in enumerate(params.names)]},
               "identifiability": ident, "noise": noise, "known": spec.known,
               "residuals": f.residuals, "validation": validation,
               "recordings": [r.name for r in recs], "validate": [r.name for r in vals],
               "compiled": params.maps.compiled,  # whether the interval maps ran as machine code
               "seconds": time.perf_counter() - t0, "provenance": provenance(time.perf_counter() - t0)}
    (d / "identified.toml").write_text(identified_toml(exp, values, hidden))
    return summary

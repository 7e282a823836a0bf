"""docs/control.md's plan made for the motor lag: the shipped robustness study with the lag declared, and blind.

    .venv/bin/python -m benchmarks.studies.planned_timing --out build/planned_timing

The shipped study's plant (``robustness.toml``: +-10 % parameter errors, 5 ms clutch jitter, a 10 ms motor lag, the
friction clutches) on the same samples (``--samples``, seed 7), every controller, no one-factor sweeps, twice:

- ``blind``: as shipped, the plan made for ideal motors (the lag is the table's, a plant error);
- ``planned``: ``[actuator] motor_lag = 0.01``: the plan made for that lag (a state from rest), the plant the same
  (the table's lag defaults to the declared one), the MPC re-planning with the lag as a state.

Per study and controller: the nominal speed, the p5 and mean speed, and the p5 and mean of each sample's speed as a
fraction of its re-planned bound (the same in both: the bound is the plant's), on ideal and on friction clutches.
Writes ``planned_timing.json`` with the provenance.
"""

from __future__ import annotations

import sys
import tempfile
import tomllib
from pathlib import Path

CONTROLLERS = ("open_loop", "lqr_time", "lqr_state", "mpc")
LAG = 0.01  # s, the shipped study's plant lag


def _row(s: dict, c: str) -> dict:
    versus = s["oracle"]["versus"][c]
    out = {"v_tcp_nominal": s[c]["v_tcp_nominal"], "v_tcp_p5": s[c]["v_tcp_p5"], "v_tcp_mean": s[c]["v_tcp_mean"],
           "ratio_p5": versus["ratio_p5"], "ratio_mean": versus["ratio_mean"]}
    if "friction" in s and c in s["friction"]:
        out["friction_p5"] = s["friction"][c]["v_tcp_p5"]
    return out


def study(samples: int = 48) -> dict:
    from bistiff.experiments.config import shipped_files
    from bistiff.robustness.run import robustness

    base = tomllib.loads(shipped_files()["robustness"].read_text())
    table = {**base["robustness"], "samples": samples, "seed": 7, "controllers": list(CONTROLLERS),
             "one_factor": False}
    planned_table = {k: v for k, v in table.items() if k != "motor_lag"}  # the plant's lag: the declared one
    variants = {"blind": {**base, "robustness": table},
                "planned": {**base, "actuator": {**base["actuator"], "motor_lag": LAG}, "robustness": planned_table}}
    out: dict = {"samples": samples, "seed": 7, "motor_lag": LAG}
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in variants.items():
            s = robustness(data, Path(tmp) / name, progress=lambda m: print(m, file=sys.stderr, flush=True))
            out[name] = {"planned_for": s["planned_for"], "plant_motor_lag": s["spec"]["motor_lag"],
                         "oracle_mean": s["oracle"]["v_tcp_mean"], **{c: _row(s, c) for c in CONTROLLERS}}
    return out


def main(argv: list[str] | None = None) -> int:
    """The study from the command line."""
    from benchmarks.studies import measured

    return measured.main(__doc__, "build/planned_timing", "planned_timing.json", study, {"samples": 48}, argv=argv)


if __name__ == "__main__":
    sys.exit(main())

"""The Panda throw of examples/panda from the command line (issue 31's "done when"), and its plan replayed on
an independent model: pinocchio's dynamics of the same URDF with the BSA's equations written here."""

import csv
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bistiff.cli import main
from tests.helpers.paths import EXAMPLES

THROW = EXAMPLES / "panda" / "throw.toml"


@pytest.fixture(scope="module")
def throw(tmp_path_factory):
    out = tmp_path_factory.mktemp("panda") / "throw"
    assert main(["run", str(THROW), "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_the_throw_runs_and_holds_the_urdf_limits(throw):
    out, s = throw
    assert s["ipopt_status"] == "Solve_Succeeded" and s["joints"] == ["panda_joint2", "panda_joint4"]
    d = s["throw_distance"]
    assert d["replay"] == pytest.approx(d["optimiser"], rel=1e-6) and d["replay"] > 3.0  # measured 3.7435 m
    assert all(p["held"] for p in s["position_limits"].values()) and set(s["position_limits"]) == {"q1", "q2"}
    spring = s["limits"]["spring_torque"]
    assert spring["limit"] == [87.0, 87.0] and max(spring["replay_utilisation"]) <= 1 + 1e-3
    assert abs(s["mujoco"]["rel_diff"]) < 1e-5
    assert [st["success"] for st in s["history"][0]["starts"]] == [True] * 4  # the multistart: four starts
    assert s["objective"] == min(st["objective"] for st in s["history"][0]["starts"])
    assert json.loads((out / "experiment.json").read_text())["joints"] == ["panda_joint2", "panda_joint4"]
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    for col in ("q1", "q2", "dq1", "dq2", "theta1", "theta2", "psi1", "psi2", "dpsi1", "dpsi2"):
        assert col in header
    assert (out / "controls.csv").read_text().startswith("t_start,t_end,mode,u1,u2\n")
    for name in ("animation.gif", "animation_launch.png", "fig_sketch.png", "fig_results.png"):
        assert (out / name).stat().st_size > 1000


def _pinocchio_replay(summary: dict, controls: list[dict]) -> float:
    """The plan's controls on pinocchio's M(q), h(q, dq) with eq. (1)'s BSA written here; v_TCP at t_f."""
    import pinocchio as pin

    from bistiff.model.urdf import pinocchio_model, resolve_package

    exp = summary["experiment"]
    full = pinocchio_model(resolve_package(exp["robot"]["urdf"]))
    keep = exp["robot"]["joints"]
    lock = [full.getJointId(n) for n in list(full.names)[1:] if n not in keep]
    q_lock = pin.neutral(full)
    for name, v in exp["robot"]["locked"].items():
        q_lock[full.joints[full.getJointId(name)].idx_q] = v
    model = pin.buildReducedModel(full, lock, q_lock)
    data, frame = model.createData(), model.getFrameId(exp["robot"]["tcp_frame"])
    n = model.nv
    K, Js = np.full(n, exp["actuator"]["stiffness"]), np.full(n, exp["actuator"]["spring_inertia"])
    B = np.diag(Js)

    def constraint(mode):
        C = np.zeros((n, 2 * n))
        for i, c in enumerate(mode.split("-")):
            C[i, i] = 1.0
            if c == "SEA":
                C[i, n + i] = -1.0  # dpsi_i = dq_i; DEC: dpsi_i = 0
        return C

    def kkt(Pi, C, rhs):
        A = np.block([[Pi, C.T], [C, np.zeros((n, n))]])
        return np.linalg.solve(A, np.concatenate([rhs, np.zeros(n)]))[:2 * n]

    def rhs(t, y, u, C):
        theta, psi, q, dpsi, dq = np.split(y, 5)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.rnea(model, data, q, dq, np.zeros(n))
        Pi = np.block([[B, np.zeros((n, n))], [np.zeros((n, n)), M]])
        force = np.concatenate([K * (theta - psi), -h])
        return np.concatenate([u, dpsi, dq, kkt(Pi, C, force)])

    y = np.asarray(summary["x0"], float)
    mode = None
    for row in controls:
        C = constraint(row["mode"])
        if row["mode"] != mode:  # the jump into the mode: the impulsive reset of eq. (5)
            theta, psi, q, dpsi, dq = np.split(y, 5)
            M = pin.crba(model, data, q)
            Pi = np.block([[B, np.zeros((n, n))], [np.zeros((n, n)), np.triu(M) + np.triu(M, 1).T]])
            y = np.concatenate([theta, psi, q, kkt(Pi, C, Pi @ np.concatenate([dpsi, dq]))])
            mode = row["mode"]
        u = np.array([row["u1"], row["u2"]])
        sol = solve_ivp(rhs, (row["t_start"], row["t_end"]), y, args=(u, C), rtol=1e-11, atol=1e-12, method="DOP853")
        y = sol.y[:, -1]
    q, dq = y[2 * n:3 * n], y[4 * n:]
    pin.forwardKinematics(model, data, q, dq)
    pin.updateFramePlacements(model, data)
    v = pin.getFrameVelocity(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
    return float(np.linalg.norm(v))


def test_the_plan_replays_on_pinocchio(throw):
    out, s = throw
    with (out / "controls.csv").open() as f:
        rows = [{k: (v if k == "mode" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
    assert _pinocchio_replay(s, rows) == pytest.approx(s["replay_v_tcp"], rel=1e-6)


def test_discover_on_the_panda(tmp_path):
    """Sequences whose first stage frees a loaded link are refused as such (not errors); the contact-implicit
    formulation starts coupled where the springs hold gravity, and its polished plan succeeds."""
    from bistiff.discover.run import discover
    from bistiff.experiments.config import load

    s = discover(load(THROW), tmp_path / "d", max_length=1, workers=1, contact_implicit=True, contact_intervals=20)
    assert s["n_sequences"] == 4 and s["best"]["sequence"] == ["SEA-SEA"]
    ci = s["contact_implicit"]
    assert ci["sequence"][0] == "SEA-SEA" and ci["polished"]["status"] == "Solve_Succeeded"
    with (tmp_path / "d" / "ranking.csv").open() as f:
        statuses = [r["status"] for r in csv.DictReader(f)]
    assert sum(st.startswith('refused: robot.start = "equilibrium"') for st in statuses) == 3, statuses

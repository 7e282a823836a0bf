"""Experiment files and inputs the tests share: a small two-link experiment (``BASE``, its VSA ``VSA``), the
CLI as a subprocess (``cli``), a text edit that must apply (``sub``), and the tables of bad inputs with the
message each must give (``BAD``: experiment files; ``CONTROLS_CASES``: controls files)."""

import os
import subprocess
import sys

BASE = """
name = "t"
gravity = 9.81
[[links]]
mass = 5.0
length = 0.34
inertia = 0.0453
[[links]]
mass = 4.6
length = 0.34
inertia = 0.0492
[actuator]
kind = "bsa"
stiffness = 100.0
spring_inertia = 0.001
motor_velocity_max = 2.0
[problem]
t_f = 0.2
modes = ["SEA-DEC", "DEC-SEA"]
objective = "max_tcp_speed"
[method]
intervals = [8, 4]
[simulate]
controls = "constant"
constant = [2.0, 2.0]
switch_times = [0.0, 0.15]
"""

VSA = BASE.replace('kind = "bsa"\nstiffness = 100.0\nspring_inertia = 0.001\n', 'kind = "vsa"\n').replace(
    'modes = ["SEA-DEC", "DEC-SEA"]\n', "").replace("intervals = [8, 4]", "intervals = 8").replace(
    "constant = [2.0, 2.0]\nswitch_times = [0.0, 0.15]\n", "constant = [2.0, 2.0, 0.0, 0.0]\n")


def cli(*args, cwd=None, timeout=120):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "bistiff.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, env=env)


def sub(old, new, text=BASE):
    assert old in text, old
    return text.replace(old, new, 1)


# (id, file text or None for no file, command, expected message, exit code)
BAD = [
    ("negative mass", sub("mass = 4.6", "mass = -4.6"), "check", "links[1].mass = -4.6: must be > 0 kg", 2),
    ("zero mass", sub("mass = 5.0", "mass = 0"), "check", "links[0].mass = 0: must be > 0 kg", 2),
    ("zero length", sub("length = 0.34", "length = 0.0"), "check",
     "links[0].length = 0: must be > 0 m", 2),
    ("negative length", sub("length = 0.34", "length = -1"), "check", "links[0].length = -1: must be > 0 m", 2),
    ("negative inertia", sub("inertia = 0.0453", "inertia = -0.1"), "check",
     "links[0].inertia = -0.1: must be >= 0 kg m^2", 2),
    ("com beyond link", sub("inertia = 0.0453", "inertia = 0.0453\ncom = 0.5"), "check",
     "links[0].com = 0.5: must be <= 0.34 m", 2),
    ("negative K", sub("stiffness = 100.0", "stiffness = -5"), "check",
     "actuator.stiffness[0] = -5: must be > 0 Nm/rad", 2),
    ("K list too long", sub("stiffness = 100.0", "stiffness = [1, 2, 3]"), "check",
     "actuator.stiffness has 3 entries: must be one number or one per joint (2)", 2),
    ("zero J_s", sub("spring_inertia = 0.001", "spring_inertia = 0.0"), "check",
     "actuator.spring_inertia[0] = 0: must be > 0 kg m^2", 2),
    ("zero motor limit", sub("motor_velocity_max = 2.0", "motor_velocity_max = 0"), "check",
     "actuator.motor_velocity_max = 0: must be > 0 rad/s", 2),
    ("zero t_f", sub("t_f = 0.2", "t_f = 0"), "check", "problem.t_f = 0: must be > 0 s", 2),
    ("negative t_f", sub("t_f = 0.2", "t_f = -0.2"), "check", "problem.t_f = -0.2: must be > 0 s", 2),
    ("infinite t_f", sub("t_f = 0.2", "t_f = inf"), "check", "problem.t_f = inf: must be finite", 2),
    ("NaN mass", sub("mass = 5.0", "mass = nan"), "check", "links[0].mass = nan: must be finite", 2),
    ("negative gravity", sub("gravity = 9.81", "gravity = -9.81"), "check", "gravity = -9.81: must be >= 0 m/s^2", 2),
    ("switch after t_f", sub("switch_times = [0.0, 0.15]", "switch_times = [0.0, 0.3]"), "check",
     "simulate.switch_times[1] = 0.3: must be <= 0.2 s", 2),
    ("switch not increasing", sub("switch_times = [0.0, 0.15]", "switch_times = [0.0, 0.0]"), "check",
     "simulate.switch_times[1] = 0: must be > the one before (0)", 2),
    ("first switch not 0", sub("switch_times = [0.0, 0.15]", "switch_times = [0.05, 0.15]"), "check",
     "simulate.switch_times[0] = 0.05: must be 0 (the start of the first mode)", 2),
    ("unknown actuator kind", sub('kind = "bsa"', 'kind = "bsx"'), "check",
     "actuator.kind = 'bsx': must be one of bsa, vsa, sea, rigid; did you mean 'bsa'?", 2),
    ("unknown mode name", sub('"DEC-SEA"]', '"FOO-SEA"]'), "check",
     "problem.modes[1]: mode 'FOO-SEA': each joint must be DEC or SEA, e.g. 'SEA-DEC'", 2),
    ("repeated mode", sub('"DEC-SEA"]', '"SEA-DEC"]'), "check",
     "problem.modes[1] = 'SEA-DEC': repeats the mode before it; merge the stages", 2),
    ("mode for wrong joint count", sub('modes = ["SEA-DEC", "DEC-SEA"]', 'modes = ["SEA"]'), "check",
     "problem.modes[0]: mode 'SEA' names 1 joints: the robot has 2", 2),
    ("modes on a VSA", sub("[problem]\n", '[problem]\nmodes = ["SEA-DEC"]\n', VSA), "check",
     "problem.modes: the vsa actuator has no clutch modes; remove it", 2),
    ("wrong type", sub("mass = 5.0", 'mass = "five"'), "check", "links[0].mass = 'five': must be a number", 2),
    ("boolean as number", sub("t_f = 0.2", "t_f = true"), "check", "problem.t_f = True: must be a number", 2),
    ("unknown key", sub("mass = 5.0", "mas = 5.0"), "check", "links[0].mas: unknown key; did you mean 'mass'?", 2),
    ("unknown table", sub("[problem]", "[problme]"), "check", "problme: unknown key; did you mean 'problem'?", 2),
    ("unknown objective", sub('objective = "max_tcp_speed"', 'objective = "max_speed"'), "check",
     "problem.objective = 'max_speed': must be one of max_tcp_speed, min_effort, max_tcp_velocity, "
     "max_throw_distance; did you mean 'max_tcp_speed'?", 2),
    ("min effort without target", sub('objective = "max_tcp_speed"', 'objective = "min_effort"'), "check",
     'problem.target_speed: missing (a number in m/s) for objective = "min_effort"', 2),
    ("durations not summing", sub("t_f = 0.2", "t_f = 0.2\ndurations = [0.1, 0.2]"),
     "check",
     "problem.durations sum to 0.3 s: must sum to t_f = 0.2 s", 2),
    ("zero intervals", sub("intervals = [8, 4]", "intervals = [0, 4]"), "check",
     "method.intervals[0] = 0: must be >= 1", 2),
    ("unknown scheme", sub("intervals = [8, 4]", 'intervals = [8, 4]\nscheme = "gauss"'), "check",
     "method.scheme = 'gauss': must be one of legendre, radau", 2),
    ("no links", BASE.split("[[links]]")[0] + BASE.split("inertia = 0.0492\n")[1], "check",
     'links: missing or empty; give one [[links]] table per link, or robot.preset = "paper"', 2),
    ("malformed TOML", sub("t_f = 0.2", "t_f = = 0.2"), "check", "malformed TOML", 2),
    ("missing file", None, "check", "no such file", 2),
    ("unknown state in bounds", sub("t_f = 0.2", "t_f = 0.2\nstate_bounds = { q7 = [-1, 1] }"), "check",
     "problem: state_bounds: no state 'q7'; states are theta1, theta2, psi1, psi2, q1, q2, dpsi1, dpsi2, dq1, dq2", 2),
    ("horizon bounds exclude t_f", sub("t_f = 0.2", "t_f = 0.2\nt_f_bounds = [0.3, 0.5]"), "check",
     "problem.t_f_bounds[0] = 0.3: must be <= 0.2 s", 2),
    ("friction on a VSA", VSA + "[simulate.friction]\ntorque_max = 30\n", "check",
     "simulate.friction: the frictional clutch model is for the bsa actuator, not vsa", 2),
    ("negative clutch capacity", BASE + "[limits]\nclutch_torque = -5.0\n", "check",
     "limits.clutch_torque = -5: must be > 0 Nm", 2),
    ("zero spring energy limit", BASE + "[limits]\nspring_energy = 0.0\n", "check",
     "limits.spring_energy = 0: must be > 0 J", 2),
    ("limit not a number", BASE + '[limits]\nclutch_torque = "big"\n', "check",
     "limits.clutch_torque = 'big': must be a number", 2),
    ("limit list of wrong length", BASE + "[limits]\nlink_speed = [10.0, 10.0, 10.0]\n", "check",
     "limits.link_speed has 3 entries: must be one number or one per joint (2)", 2),
    ("clutch and brake limits both", BASE + "[limits]\nclutch_torque = 30.0\nbrake_torque = 20.0\n", "check",
     "limits.clutch_torque: sets brake_torque and coupling_torque; give it or brake_torque", 2),
    ("unknown limit", BASE + "[limits]\ntorque = 30.0\n", "check",
     "limits.torque: unknown key; did you mean 'brake_torque'?", 2),
    ("clutch limit on a VSA", VSA + "[limits]\nclutch_torque = 30.0\n", "check",
     "limits.clutch_torque: only for the bsa actuator (the vsa has no clutches)", 2),
]


# --- controls files: (the file's text, a part of the message it must give)
CONTROLS_CASES = [
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,abc,2.0\n0.1,0.2,DEC-SEA,0,0\n", "could not convert string"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,nan,2.0\n0.1,0.2,DEC-SEA,0,0\n", "must be finite"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-XXX,2.0,2.0\n0.1,0.2,DEC-SEA,0,0\n", "mode 'SEA-XXX'"),
    ("t_start,t_end,mode,u1\n0.0,0.1,SEA-DEC,2.0\n0.1,0.2,DEC-SEA,0\n", "has 1 inputs: the bsa system takes 2"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0\n0.1,0.2,DEC-SEA,0,0\n", "row 1 has 4 values, the header 5"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,1,1\n0.1,0.2,DEC-SEA,0,0\n", "row 1 has 6 values"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,2.0\n0.1,0.05,DEC-SEA,0,0\n0.05,0.2,DEC-SEA,0,0\n",
     "row 2 ends at t = 0.05 s, not after its start 0.1 s"),
    ("t_start,t_end,mode,u1,u2\n0.05,0.1,SEA-DEC,2.0,2.0\n0.1,0.2,DEC-SEA,0,0\n", "starts at t = 0.05 s"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,2.0\n0.1,0.3,DEC-SEA,0,0\n", "ends at t = 0.3 s"),
    ("t_start,t_end,mode,u1,u2\n0.0,0.1,SEA-DEC,2.0,2.0\n0.1,0.2,DEC-SEA,0,-200\n",
     "row 2: dtheta2 = -200 is outside the input bounds [-2, 2]"),
    ("0.0,0.1,SEA-DEC,2.0,2.0\n0.1,0.2,DEC-SEA,0,0\n", "no column t_start, t_end"),
    ("t_start,t_end,mode,u1,u2\n", "no control rows"),
    ("", "no column t_start"),
    (None, "c.csv: no such file"),
]


def paper_experiment(folder, *, name: str = "m", kind: str = "bsa", intervals: str = "[6, 3]", extra: str = ""):
    """An experiment file on the paper's robot at t_f = 0.2 s (a BSA: SEA-DEC, DEC-SEA) in ``folder``; its path."""
    modes = 'modes = ["SEA-DEC", "DEC-SEA"]\n' if kind == "bsa" else ""
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\n[robot]\npreset = "paper"\n[actuator]\nkind = "{kind}"\n[problem]\n'
                    f"t_f = 0.2\n{modes}[method]\nintervals = {intervals}\n{extra}")
    return path

"""bistiff: hybrid models, simulation and optimal control of robots with clutched elastic joints.

Bi-stiffness actuators (BSA), variable stiffness actuators (VSA), series elastic actuators (SEA) and a
rigid baseline on a planar serial chain or a spatial arm, after Ossadnik et al., "BSA - Bi-Stiffness
Actuation ...", IROS 2022 (arXiv 2212.14741).

What a user's script needs, in one import::

    import bistiff as b

    exp = b.load_experiment("my.toml")               # or b.shipped_experiment("sim1")
    res = b.solve(exp.problem(), exp.method, exp.ipopt)
    replay = b.simulate(exp.system(), res.x0, res.controls(), res.schedule())

The systems and parameter objects are imported with the package; the rest (the optimiser, the simulators,
experiment files, MuJoCo's export, the controllers) on first use, so ``import bistiff`` stays light.
Inside the library every module imports from the module that defines a name, never from this facade.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.rigid import RigidSystem
from bistiff.actuators.sea import SeaSystem
from bistiff.actuators.vsa import VsaSystem
from bistiff.hybrid.modes import Clutch, Mode, all_modes
from bistiff.params import (
    BsaParams,
    ChainParams,
    ClutchParams,
    DesignSpace,
    LinkParams,
    RigidParams,
    SeaParams,
    VsaParams,
    paper_bsa,
    paper_chain,
    paper_sea,
    paper_vsa,
)
from bistiff.version import __version__

if TYPE_CHECKING:  # the lazy names below, for type checkers and editors
    from bistiff.actuators.friction import FrictionModel
    from bistiff.control.closed_loop import Loop
    from bistiff.control.lqr import LqrWeights, hybrid_lqr, plan_reference
    from bistiff.control.mpc import MpcController, run_mpc
    from bistiff.control.plant_loop import Disturbance
    from bistiff.control.replan import MpcOptions, Replanner
    from bistiff.errors import ConfigError, IntegrationError, SolveFailed
    from bistiff.experiments.config import load as load_experiment
    from bistiff.experiments.config import shipped as shipped_experiment
    from bistiff.experiments.experiment import Experiment
    from bistiff.model.spatial import SpatialChainParams
    from bistiff.mujoco.model import MjcfOptions, mjcf
    from bistiff.mujoco.replay import replay as mujoco_replay
    from bistiff.ocp.objectives import MaxTcpVelocity, MaxThrowDistance
    from bistiff.ocp.problem import Collocation, IpoptOptions, Limits, MaxTcpSpeed, MinEffort, OcpProblem
    from bistiff.ocp.result import OcpResult
    from bistiff.ocp.solve import solve
    from bistiff.simulate.clutch_commands import ClutchCommands
    from bistiff.simulate.friction import simulate_friction
    from bistiff.simulate.ideal import simulate
    from bistiff.simulate.inputs import Controls, Schedule
    from bistiff.simulate.trajectory import Trajectory

#: name -> (defining module, its name there): imported on first use (PEP 562).
_LAZY: dict[str, tuple[str, str]] = {
    **{n: ("bistiff.ocp.problem", n) for n in ("OcpProblem", "Collocation", "IpoptOptions", "MaxTcpSpeed",
                                               "MinEffort", "Limits")},
    **{n: ("bistiff.ocp.objectives", n) for n in ("MaxTcpVelocity", "MaxThrowDistance")},
    "solve": ("bistiff.ocp.solve", "solve"), "OcpResult": ("bistiff.ocp.result", "OcpResult"),
    **{n: ("bistiff.errors", n) for n in ("ConfigError", "SolveFailed", "IntegrationError")},
    "simulate": ("bistiff.simulate", "simulate"),  # the package, callable as its simulate (see there)
    "simulate_friction": ("bistiff.simulate.friction", "simulate_friction"),
    "Controls": ("bistiff.simulate.inputs", "Controls"), "Schedule": ("bistiff.simulate.inputs", "Schedule"),
    "ClutchCommands": ("bistiff.simulate.clutch_commands", "ClutchCommands"),
    "Trajectory": ("bistiff.simulate.trajectory", "Trajectory"),
    "FrictionModel": ("bistiff.actuators.friction", "FrictionModel"),
    "SpatialChainParams": ("bistiff.model.spatial", "SpatialChainParams"),
    "load_experiment": ("bistiff.experiments.config", "load"),
    "shipped_experiment": ("bistiff.experiments.config", "shipped"),
    "Experiment": ("bistiff.experiments.experiment", "Experiment"),
    "mjcf": ("bistiff.mujoco.model", "mjcf"), "MjcfOptions": ("bistiff.mujoco.model", "MjcfOptions"),
    "mujoco_replay": ("bistiff.mujoco.replay", "replay"),
    **{n: ("bistiff.control.lqr", n) for n in ("hybrid_lqr", "plan_reference", "LqrWeights")},
    **{n: ("bistiff.control.mpc", n) for n in ("MpcController", "run_mpc")},
    **{n: ("bistiff.control.replan", n) for n in ("MpcOptions", "Replanner")},
    "Loop": ("bistiff.control.closed_loop", "Loop"),
    "Disturbance": ("bistiff.control.plant_loop", "Disturbance"),
}


def __getattr__(name: str) -> Any:
    """A lazy name of the facade (``_LAZY``), imported from its defining module on first use."""
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'bistiff' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


def clear_caches() -> None:
    """Drop the Ipopt solvers and numeric functions built for systems, and what the studies' workers keep.

    They are also freed with their system (weak references); this frees them while the systems live on.
    """
    from bistiff.engine import cases
    from bistiff.ocp import transcription
    from bistiff.simulate import common

    transcription.clear_cache()
    common.clear_cache()
    cases.clear_worker_cache()


__all__ = [
    "BsaSystem", "VsaSystem", "SeaSystem", "RigidSystem", "System",
    "Clutch", "Mode", "all_modes",
    "LinkParams", "ChainParams", "BsaParams", "VsaParams", "SeaParams", "ClutchParams", "RigidParams",
    "DesignSpace", "paper_chain", "paper_bsa", "paper_vsa", "paper_sea",
    # imported on first use (_LAZY)
    "OcpProblem", "Collocation", "IpoptOptions", "MaxTcpSpeed", "MinEffort", "MaxTcpVelocity", "MaxThrowDistance",
    "Limits", "solve", "OcpResult", "ConfigError", "SolveFailed", "IntegrationError",
    "simulate", "simulate_friction", "Controls", "Schedule", "ClutchCommands", "Trajectory", "FrictionModel",
    "SpatialChainParams", "load_experiment", "shipped_experiment", "Experiment",
    "mjcf", "MjcfOptions", "mujoco_replay",
    "hybrid_lqr", "plan_reference", "LqrWeights", "MpcController", "MpcOptions", "Replanner", "run_mpc", "Disturbance",
    "Loop",
    "clear_caches", "__version__",
]

"""MuJoCo, the second opinion: bistiff's robots exported as MJCF and every plan replayed in the engine.

``mjcf(system, MjcfOptions(...))`` writes the model (``bistiff.mujoco.model``: what is modelled how, and why);
``replay(system, x0, controls, schedule, options, commands=...)`` steps it through a plan with ideal or
friction clutches (``bistiff.mujoco.replay``). The ``mujoco`` package is imported only when a replay runs.
"""

from bistiff.mujoco.model import CLUTCH_MODELS, ExportError, MjcfOptions, mjcf
from bistiff.mujoco.replay import MujocoMissing, MujocoReplay, replay

__all__ = ["CLUTCH_MODELS", "ExportError", "MjcfOptions", "MujocoMissing", "MujocoReplay", "mjcf", "replay"]

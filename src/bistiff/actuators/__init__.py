"""Robot + actuator systems, one actuator kind per file, sharing the chain model and one interface.

The BSA's frictional clutch model (``friction``, Section II-E) sits beside the BSA.
"""

from bistiff.actuators.base import System
from bistiff.actuators.bsa import BsaSystem
from bistiff.actuators.rigid import RigidSystem
from bistiff.actuators.sea import SeaSystem
from bistiff.actuators.vsa import VsaSystem

__all__ = ["System", "BsaSystem", "VsaSystem", "SeaSystem", "RigidSystem"]

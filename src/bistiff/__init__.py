"""bistiff: hybrid models, simulation and optimal control of robots with clutched elastic joints.

Bi-stiffness actuators (BSA), variable stiffness actuators (VSA), series elastic actuators (SEA) and a
rigid baseline on a planar serial chain, after Ossadnik et al., "BSA - Bi-Stiffness Actuation ...",
IROS 2022 (arXiv 2212.14741).
"""

from bistiff.actuators import BsaSystem, RigidSystem, SeaSystem, System, VsaSystem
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

__version__ = "0.1.0"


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
    "clear_caches", "__version__",
]

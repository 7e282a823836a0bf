"""A plain-data description of the paper's model: parameters, assumptions, modes, constraint matrices."""

from __future__ import annotations

from bistiff.hybrid.modes import all_modes
from bistiff.params import as_dict, paper_bsa, paper_chain, paper_vsa
from bistiff.version import __version__

ASSUMPTIONS = {
    "bsa_stiffness": "K = 100 Nm/rad per joint (not printed in the paper; the VSA's upper bound)",
    "center_of_mass": "at mid-link; Table III inertias are about the centre of mass",
    "gravity": "9.81 m/s^2 in the plane of motion; q = 0 hangs straight down",
    "initial_state": "at rest, springs relaxed: theta = psi = q = 0, all velocities zero",
    "spring_sign": "tau_k = dV/dxi = [K (psi - theta); 0] (the print has K (theta - psi), which destabilises)",
    "joint_sticking": "with several sticking clutches their torques are solved jointly, not one by one (eq. 12)",
}


def describe_paper_model() -> dict:
    """The paper model's parameters, assumptions, modes and constraint matrices, as plain data."""
    chain = paper_chain()
    return {
        "bistiff_version": __version__,
        "chain": as_dict(chain),
        "bsa": as_dict(paper_bsa()),
        "vsa": as_dict(paper_vsa()),
        "assumptions": ASSUMPTIONS,
        "modes": {m.name: m.constraint_matrix().tolist() for m in all_modes(chain.n)},
    }

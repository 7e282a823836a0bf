"""One NLP solver call as a typed record (``Attempt``): Ipopt's and the SQP's alike.

Made by ``bistiff.ocp.attempt.run`` (an Ipopt call) and ``bistiff.nlp.sqp.solve_sqp`` (SQP steps).

``ACCEPTABLE``: the statuses of a converged call (Ipopt's names, which the SQP uses too).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Attempt", "ACCEPTABLE"]

ACCEPTABLE = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


@dataclass(frozen=True, kw_only=True)
class Attempt:
    """One solver call and what it gave.

    The primal solution ``w``, the parameters ``p`` it was solved at, the objective ``f``, the solver's status,
    its iterations (SQP steps) and wall time (s), the multipliers (lam_x, lam_g, CasADi's signs) for a warm
    start, the iteration cap it stopped at (None if it did not) and the strategy step it was
    (``bistiff.ocp.attempt.record``).
    """

    w: np.ndarray
    p: np.ndarray
    f: float
    status: str
    iterations: int
    wall: float
    multipliers: tuple
    capped: int | None = None
    step: str = ""

    @property
    def ok(self) -> bool:
        """Whether the call converged (``ACCEPTABLE``)."""
        return self.status in ACCEPTABLE

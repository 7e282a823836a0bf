"""Progress of a running solve: Ipopt's iterations, passed to a listener (for the CLI's progress lines)."""

from __future__ import annotations

import contextvars
from collections.abc import Callable

import casadi as ca

import bistiff.budget as budget

__all__ = ["IterationCallback", "PROGRESS", "STEP", "current_step"]

# the progress listener of the solve() running in this context: (iteration, objective, seconds) -> None
PROGRESS: contextvars.ContextVar[Callable[[int, float, float], None] | None] = contextvars.ContextVar(
    "bistiff_solve_progress", default=None)
# the strategy step whose Ipopt call is running ("scan 3/9", "fixed durations", ...), for the progress lines
STEP: contextvars.ContextVar[str] = contextvars.ContextVar("bistiff_solve_step", default="")


def current_step() -> str:
    """The name of the strategy step whose Ipopt call is running ("" outside a named step)."""
    return STEP.get()


class IterationCallback(ca.Callback):
    """Ipopt's iterations, passed to ``listener(iteration, objective)`` while a solve runs (progress)."""

    def __init__(self, nx: int, ng: int, npar: int):
        ca.Callback.__init__(self)
        self.sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": npar, "p": npar}
        self.listener: Callable[[int, float], None] | None = None
        self.iteration = 0
        self.cap: int | None = None  # this call's iteration limit (below the solver's max_iter), or None
        self.capped = False  # the last call was stopped at ``cap``
        self.interrupted = False
        self.out_of_time = False
        self.construct("iterations", {})

    def get_n_in(self) -> int:
        """One input per output of nlpsol."""
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        """A single (ignored) return code."""
        return 1

    def get_name_in(self, i: int) -> str:
        """The nlpsol output names."""
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        """The return code's name."""
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """Dense vectors of the NLP's sizes."""
        return ca.Sparsity.dense(self.sizes.get(ca.nlpsol_out(i), 0), 1)

    def eval(self, arg: list) -> list:
        """Count the iteration and tell the listener; 0 lets Ipopt go on.

        With ``cap``, stop once Ipopt starts iteration cap + 1 (this is called before Ipopt's convergence test,
        so a call that converges within ``cap`` iterations runs exactly as without the cap).
        """
        try:
            self.iteration += 1
            if self.listener is not None:
                self.listener(self.iteration, float(arg[ca.nlpsol_out().index("f")]))
            if self.cap is not None and self.iteration > self.cap + 1:  # the first call is iteration 0
                self.capped = True
                return [1]
            if budget.expired():  # the run's wall-clock budget: stop here, the caller raises BudgetExceeded
                self.out_of_time = True
                return [1]
        except KeyboardInterrupt:  # Ctrl-C (or the CLI's SIGTERM) here: ask Ipopt to stop, and say why
            self.interrupted = True
            return [1]
        return [0]



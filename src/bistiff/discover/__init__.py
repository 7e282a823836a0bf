"""Discovery of clutch mode sequences: enumerate, solve each in parallel (local processes or Dask), rank."""

from bistiff.discover.enumerate import CaseSpec, distinct_optima, effective_sequence, sequences, solve_case
from bistiff.discover.run import discover

__all__ = ["sequences", "CaseSpec", "solve_case", "effective_sequence", "distinct_optima", "discover"]

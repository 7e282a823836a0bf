"""Solvers of CasADi NLPs beside Ipopt: ``sqp``, a structure-keeping SQP for warm re-solves."""

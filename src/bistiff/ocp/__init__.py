"""Optimal control: multi-stage direct collocation with free stage durations and jump maps between stages."""

from bistiff.ocp.problem import Collocation, IpoptOptions, MaxTcpSpeed, MinEffort, OcpProblem
from bistiff.ocp.result import OcpResult, SolveFailed
from bistiff.ocp.solve import solve

__all__ = ["OcpProblem", "MaxTcpSpeed", "MinEffort", "Collocation", "IpoptOptions", "solve", "OcpResult",
           "SolveFailed"]

"""How symbolic expressions become CasADi Functions here (one way, used by every layer)."""

from __future__ import annotations

from functools import cached_property

import casadi as ca

__all__ = ["sx_function", "ChainFunctions"]

_FN_OPTS = {"cse": True}


def sx_function(name: str, inputs: list, outputs: list, in_names: list[str], out_names: list[str]) -> ca.Function:
    """An SX Function with common-subexpression elimination and named inputs and outputs."""
    return ca.Function(name, inputs, outputs, in_names, out_names, _FN_OPTS)


class ChainFunctions:
    """The link-side Functions of a chain model (planar ``Chain``, spatial ``SpatialChain``), built once each.

    From the model's symbols ``q``, ``dq`` and expressions ``M_expr``, ``h_expr``, ``kinetic_expr``,
    ``potential_expr``, ``tcp_expr``, ``jacobian_expr``, ``tcp_velocity_expr``, ``points_expr``.
    """

    q: ca.SX
    dq: ca.SX
    parameters: ca.SX  # symbols the expressions hold beside q and dq (an uncertain model's errors), else empty
    M_expr: ca.SX
    h_expr: ca.SX
    kinetic_expr: ca.SX
    potential_expr: ca.SX
    tcp_expr: ca.SX
    jacobian_expr: ca.SX
    tcp_velocity_expr: ca.SX
    points_expr: ca.SX

    def _with_parameters(self, inputs: list, names: list[str]) -> tuple[list, list[str]]:
        """The inputs and their names, the ``parameters`` (``e``) after them where the model has any."""
        if self.parameters.numel() == 0:
            return inputs, names
        return [*inputs, self.parameters], [*names, "e"]

    @cached_property
    def M(self) -> ca.Function:
        """Mass matrix M(q), n x n, kg m^2 (M(q, e) for an uncertain model)."""
        inputs, names = self._with_parameters([self.q], ["q"])
        return ca.Function("M", inputs, [self.M_expr], names, ["M"])

    @cached_property
    def h(self) -> ca.Function:
        """Coriolis, centrifugal and gravity torques h(q, dq), Nm (h(q, dq, e) for an uncertain model)."""
        inputs, names = self._with_parameters([self.q, self.dq], ["q", "dq"])
        return ca.Function("h", inputs, [self.h_expr], names, ["h"])

    @cached_property
    def energy(self) -> ca.Function:
        """Link kinetic and gravity potential energy (J); potential is zero at the base's height."""
        inputs, names = self._with_parameters([self.q, self.dq], ["q", "dq"])
        return ca.Function("link_energy", inputs, [self.kinetic_expr, self.potential_expr], names,
                           ["kinetic", "potential"])

    @cached_property
    def tcp(self) -> ca.Function:
        """TCP position, m, and TCP Jacobian (one row per coordinate, one column per joint)."""
        return ca.Function("tcp", [self.q], [self.tcp_expr, self.jacobian_expr], ["q"], ["p", "J"])

    @cached_property
    def tcp_velocity(self) -> ca.Function:
        """TCP velocity, m/s, and TCP speed |J dq|, m/s."""
        v = self.tcp_velocity_expr
        return ca.Function("tcp_velocity", [self.q, self.dq], [v, ca.norm_2(v)], ["q", "dq"], ["v", "speed"])

    def link_points(self) -> ca.Function:
        """The joints' and the TCP's positions (d x (n + 1)), m: the kinematics M(q) and the TCP are built on."""
        fn = self.__dict__.get("_link_points")
        if fn is None:
            fn = self.__dict__["_link_points"] = ca.Function("link_points", [self.q], [self.points_expr], ["q"],
                                                             ["points"])
        return fn

"""Multiple shooting with exact sensitivities: the one integrator over a recording's samples or a horizon's nodes.

``integrator``: the RK4 scheme and ``IntervalMaps``, the map of one sample interval of a hybrid model (a mode's
flow, or the flow into a switch, its jump and the flow after it) with its Jacobians in the state and the
parameters, from the system's own flows and jumps (no second copy of the dynamics).
"""

"""The paper's room: Simulations 1-3, the model description, ``bistiff reproduce`` and the report."""

"""The paper's experiments as configs + pure run() functions that write data with provenance."""

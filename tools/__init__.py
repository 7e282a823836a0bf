"""Maintainers' tools: the docs' numbers and tables (``tools.docs``), mutation testing, run comparison."""

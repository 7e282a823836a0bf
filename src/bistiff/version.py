"""The package's version and its one-line summary (the facade re-exports ``__version__``; the CLI prints both)."""

__version__ = "0.1.0"
SUMMARY = "bistiff: hybrid models, simulation and optimal control of robots with clutched elastic joints."

__all__ = ["__version__", "SUMMARY"]

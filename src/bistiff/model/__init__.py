"""Rigid-body models of the link side."""

from bistiff.model.chain import Chain

__all__ = ["Chain"]

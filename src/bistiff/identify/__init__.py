"""Identify the plant from recordings of a real prototype: recordings in, parameters with their uncertainty out."""

"""Robustness studies: Monte Carlo of open-loop and closed-loop controllers over model and timing errors."""

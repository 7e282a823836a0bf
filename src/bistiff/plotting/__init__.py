"""Figures: functions from results to matplotlib Figures. They never show or save; the caller decides."""

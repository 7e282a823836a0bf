"""Plans solved through a smoothing homotopy over the one transcription: friction clutches, contact-implicit modes.

``driver.homotopy`` is the one loop: a sequence of smoothing widths, each solve warm-started from the last
converged one, a failed step retried half-way (geometrically). ``friction_plan`` (Simulation 3's plans on
Coulomb clutches) and ``contact_implicit`` (the optimiser choosing the clutch states) drive it.
"""

"""What the closed-loop tests share: the grid of their plans (the shipped robustness study's, coarse)."""

from bistiff.ocp import Collocation

METHOD = Collocation(degree=3, scheme="legendre", intervals=(20, 10))

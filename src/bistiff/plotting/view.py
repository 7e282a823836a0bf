"""How a chain is drawn flat: the planar chain in its plane, a spatial arm in a fixed oblique view.

A spatial arm's points (joints, TCP; the URDF's frame, z up) are projected orthographically onto the screen of
a camera at azimuth ``AZIMUTH`` about z (from the x axis) and elevation ``ELEVATION`` above the floor: screen
right = (-sin a, cos a, 0), screen up = (-cos a sin e, -sin a sin e, cos e). Every figure and animation of a
spatial arm uses this one view, so the sketch, the animation and the still agree.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from bistiff.model.chain import Chain
from bistiff.model.spatial import SpatialChain, SpatialChainParams
from bistiff.params import ChainParams

__all__ = ["AZIMUTH", "ELEVATION", "project", "points_function", "reach", "axis_labels"]

AZIMUTH = math.radians(-60.0)  # the camera looks from the front right (x forward, y left)
ELEVATION = math.radians(20.0)


def _screen() -> np.ndarray:
    a, e = AZIMUTH, ELEVATION
    return np.array([[-math.sin(a), math.cos(a), 0.0],
                     [-math.cos(a) * math.sin(e), -math.sin(a) * math.sin(e), math.cos(e)]])


def project(points: np.ndarray) -> np.ndarray:
    """3 x k points (m) as 2 x k screen coordinates (m) of the oblique view."""
    return _screen() @ np.asarray(points, float)


@lru_cache(maxsize=8)
def _model(chain: SpatialChainParams) -> SpatialChain:
    """The symbolic model of a spatial chain, built once per chain (the sketch, the frames, the still, the reach)."""
    return SpatialChain(chain)


def points_function(chain: ChainParams | SpatialChainParams) -> ca.Function:
    """Q -> the chain's points drawn flat (2 x (n + 1): joints, then the TCP), m."""
    if isinstance(chain, ChainParams):
        return Chain(chain).link_points()
    model = _model(chain)
    return ca.Function("view_points", [model.q], [ca.DM(_screen()) @ model.points_expr], ["q"], ["points"])


def reach(chain: ChainParams | SpatialChainParams) -> float:
    """The chain's length from its first joint to the TCP along the links, at q = 0 (m)."""
    if isinstance(chain, ChainParams):
        return float(sum(lk.length for lk in chain.links))
    pts = np.asarray(_model(chain).link_points()(np.zeros(chain.n)), float)
    return float(np.linalg.norm(np.diff(pts, axis=1), axis=0).sum()) + float(np.linalg.norm(pts[:, 0]))


def axis_labels(chain: ChainParams | SpatialChainParams) -> tuple[str, str]:
    """The labels of the drawing's axes."""
    if isinstance(chain, ChainParams):
        return "x [m]", "y [m]"
    return f"right [m] (view: az {math.degrees(AZIMUTH):g}, el {math.degrees(ELEVATION):g} deg)", "up [m]"

"""Plane geometry of the support polygon: convex hulls and point-in-polygon tests.

Both are thin wrappers of installed libraries (``scipy.spatial.ConvexHull``,
``matplotlib.path.Path``) that fix the conventions the body and the loop rely
on: polygons are counter-clockwise seen from above, x and y in metres, and a
point on the boundary counts as inside.
"""
import numpy as np
from matplotlib.path import Path
from scipy.spatial import ConvexHull, QhullError

#: a point at most this far outside a polygon's edge still counts as inside (m)
BOUNDARY_TOLERANCE = 1e-9
#: the bounding-box pre-test's margin (m), far wider than the tolerance
_BOX_MARGIN = 1e-6


def convex_hull(points):
    """Counter-clockwise convex hull of 2-D points.

    The hull starts at its lexicographically smallest vertex (least x, then
    least y) and lists no point that lies on an edge.  Degenerate inputs give
    what they span: no point, one point, or the two end points of a segment
    (fewer than three distinct points, or all of them on one line).

    Parameters
    ----------
    points : array_like, shape (n, 2)
        x and y (m).

    Returns
    -------
    ndarray, shape (k, 2)
        The hull's vertices (m), ``k`` = 0 for no points.
    """
    unique = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(unique) <= 2:       # np.unique sorts rows lexicographically
        return unique
    try:
        vertices = ConvexHull(unique).vertices   # counter-clockwise in 2-D
    except QhullError:         # all points on one line: Qhull finds no area
        return unique[[0, -1]]
    # unique is sorted, so the smallest index is the lexicographically smallest vertex
    return unique[np.roll(vertices, -int(np.argmin(vertices)))]


def point_in_polygon(pt, poly):
    """Whether a 2-D point lies in a counter-clockwise polygon, boundary included.

    Parameters
    ----------
    pt : array_like, shape (2,)
        The point, x and y (m).
    poly : array_like, shape (k, 2)
        The polygon's vertices (m), counter-clockwise, not repeating the first
        one at the end.  Fewer than three vertices enclose nothing.

    Returns
    -------
    bool
        True if ``pt`` is inside or at most :data:`BOUNDARY_TOLERANCE` outside.
    """
    poly = np.asarray(poly, dtype=float).reshape(-1, 2)
    if len(poly) < 3:
        return False
    # a point clearly outside the bounding box is outside (the common case in a walk's
    # tick, and far cheaper than building the path)
    x, y = float(pt[0]), float(pt[1])
    xs, ys = poly.T.tolist()            # Python floats: cheaper than NumPy at every tick
    if not (min(xs) - _BOX_MARGIN <= x <= max(xs) + _BOX_MARGIN
            and min(ys) - _BOX_MARGIN <= y <= max(ys) + _BOX_MARGIN):
        return False
    path = Path(np.vstack([poly, poly[:1]]), closed=True)
    # matplotlib widens a counter-clockwise path by radius / 2 on each side
    return bool(path.contains_point(np.asarray(pt, dtype=float).reshape(2),
                                    radius=2 * BOUNDARY_TOLERANCE))

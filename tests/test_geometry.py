"""Plane geometry of the support polygon: convex hull and point-in-polygon."""
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from mlmp_brian.geometry import BOUNDARY_TOLERANCE, convex_hull, point_in_polygon


def _monotone_chain(points):
    """Reference hull (Andrew's monotone chain, the body's hand-written hull before
    scipy): counter-clockwise from the lexicographically smallest point, no point
    on an edge; fewer than three distinct points come back sorted."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2))))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _signed_area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _distance_outside(pt, poly):
    """Reference: how far (m) ``pt`` lies outside the counter-clockwise convex polygon
    (largest distance beyond an edge's line; <= 0 inside)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    edge = b - a
    cross = edge[:, 0] * (pt[1] - a[:, 1]) - edge[:, 1] * (pt[0] - a[:, 0])
    return float(np.max(-cross / np.linalg.norm(edge, axis=1)))


# ------------------------------------------------------------------ convex hull
def test_convex_hull():
    hull = convex_hull([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    assert len(hull) == 4 and not any(np.allclose(v, [0.5, 0.5]) for v in hull)


def test_hull_drops_inner_points_and_starts_at_the_smallest_vertex():
    hull = convex_hull([[1, 1], [0, 1], [0.5, 0.5], [1, 0], [0, 0]])
    assert hull.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]
    assert _signed_area(hull) == pytest.approx(1.0)      # counter-clockwise


def test_hull_drops_points_on_an_edge_and_repeated_points():
    hull = convex_hull([[0, 0], [2, 0], [1, 0], [2, 2], [0, 2], [0, 2], [0, 1]])
    assert hull.tolist() == [[0, 0], [2, 0], [2, 2], [0, 2]]


@pytest.mark.parametrize("points, expected", [
    ([], np.zeros((0, 2))),
    ([[1, 2]], [[1, 2]]),
    ([[1, 2], [1, 2]], [[1, 2]]),
    ([[3, 0], [1, 2]], [[1, 2], [3, 0]]),                     # sorted
    ([[0, 0], [1, 1], [2, 2], [0.5, 0.5]], [[0, 0], [2, 2]]),  # collinear: the end points
    ([[0, 3], [0, 0], [0, 1]], [[0, 0], [0, 3]]),
])
def test_degenerate_hulls_are_what_the_points_span(points, expected):
    hull = convex_hull(points)
    assert hull.shape == np.asarray(expected, dtype=float).reshape(-1, 2).shape
    assert np.array_equal(hull, np.asarray(expected, dtype=float).reshape(-1, 2))
    assert np.array_equal(hull, _monotone_chain(points))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(-20, 20), st.integers(-20, 20)), max_size=12))
def test_hull_equals_the_monotone_chain(points):
    """Exactly the hand-written hull it replaced, order included (integer points, so
    that collinear and repeated points are exact)."""
    expected = _monotone_chain(points)
    hull = convex_hull(points)
    assert hull.shape == expected.shape and np.array_equal(hull, expected)


# ------------------------------------------------------------- point in polygon
SQUARE = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]])


@pytest.mark.parametrize("pt", [(0.05, 0.05), (0.0, 0.05), (0.1, 0.05), (0.05, 0.1),
                                (0.05, 0.0), (0.0, 0.0), (0.1, 0.1),
                                (0.1 + 0.5e-9, 0.05), (0.05, -0.5e-9)])
def test_inside_and_boundary_count_as_inside(pt):
    assert point_in_polygon(pt, SQUARE)


@pytest.mark.parametrize("pt", [(0.1 + 1e-6, 0.05), (-1e-6, 0.05), (0.05, 0.1 + 1e-6),
                                (0.05, -3 * BOUNDARY_TOLERANCE), (0.2, 0.2), (-0.01, -0.01)])
def test_outside_beyond_the_tolerance_is_outside(pt):
    assert not point_in_polygon(pt, SQUARE)


@pytest.mark.parametrize("poly", [np.zeros((0, 2)), [[0, 0]], [[0, 0], [1, 0]]])
def test_fewer_than_three_vertices_enclose_nothing(poly):
    assert not point_in_polygon((0, 0), poly)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)), min_size=3,
                max_size=8),
       st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))
def test_point_in_polygon_agrees_with_the_distance_to_the_edges(points, pt):
    """Against a plain reference: a point is inside a convex counter-clockwise polygon
    when it is on the inner side of every edge.  Points within 1e-6 m of an edge's
    line are left out (the two differ only in how a tolerance is measured)."""
    poly = convex_hull(points)
    assume(len(poly) >= 3 and _signed_area(poly) > 1e-6)
    d = _distance_outside(np.array(pt), poly)
    assume(abs(d) > 1e-6)
    assert point_in_polygon(pt, poly) == (d < 0)

"""Ground made of straight segments: parsing, validation and the height profile.

A terrain is a list of ``(length m, slope deg)`` segments, walked along +x from
x = 0, the start of the first segment (``mlmp walk --terrain
1.5:0,1.5:11,1:0,1.5:-8,2:0``).  A segment's length is measured along its own
surface (a 1.5 m ramp at 11 deg is 1.5 m of ground to walk, 1.47 m of x); a
positive slope rises along +x.  The profile is continuous: each segment starts
where the one before ends, at height 0 for x = 0.  Before x = 0 the first
segment's slope continues, after the last segment's end the last one's, so the
profile is defined for every x (the world builds the ground that far).

This module is plain numpy; :func:`mlmp_brian.world.build_terrain` turns a
:class:`Terrain` into PyBullet collision boxes.
"""
import math

import numpy as np

from mlmp_brian.errors import InputError

#: what ``--terrain`` expects, for the error messages
EXPECTED = ("expected LENGTH:SLOPE segments separated by commas (m > 0 along the ground, "
            "deg), e.g. 1.5:0,1.5:11,1:0")


class Terrain:
    """A ground profile of straight segments.

    Parameters
    ----------
    segments : sequence of (float, float)
        ``(length, slope)`` of each segment: length (m, along the surface, > 0)
        and slope (deg, positive uphill along +x).
    source : str
        The option or key named in an error (default ``--terrain``).

    Attributes
    ----------
    segments : tuple of (float, float)
    starts : ndarray, shape (n,)
        x (m) where each segment starts (``starts[0]`` is 0).
    vertices : ndarray, shape (n + 1, 2)
        x, z (m) of the segments' ends: the profile's corners.
    """

    def __init__(self, segments, source="--terrain"):
        try:
            items = [tuple(s) for s in segments]
        except TypeError:
            raise InputError(EXPECTED, key=source) from None
        if not items or any(len(s) != 2 for s in items):
            raise InputError(EXPECTED, key=source)
        out = []
        for n, (length, slope) in enumerate(items):
            ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in
                     (length, slope))
            if not ok or not (math.isfinite(length) and math.isfinite(slope)) or length <= 0:
                raise InputError(f"segment {n + 1} is {length!r}:{slope!r}: expected a length "
                                 "> 0 m and a finite slope (deg), e.g. 1.5:0,1.5:11,1:0",
                                 key=source)
            if abs(slope) >= 90.0:
                raise InputError(f"segment {n + 1} has a slope of {slope} deg; expected "
                                 "|slope| < 90 deg", key=source)
            out.append((float(length), float(slope)))
        self.segments = tuple(out)
        rad = np.radians([s for _, s in out])
        lengths = np.array([length for length, _ in out])
        steps = np.column_stack([lengths * np.cos(rad), lengths * np.sin(rad)])
        self.vertices = np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])
        self.starts = self.vertices[:-1, 0].copy()
        self._tan = np.tan(rad)

    def __repr__(self):
        return f"Terrain({list(self.segments)!r})"

    @property
    def end_start(self):
        """x (m) where the last segment starts (walking past it reaches the end)."""
        return float(self.starts[-1])

    def as_list(self):
        """The segments as ``[[length, slope], ...]`` (for JSON)."""
        return [list(s) for s in self.segments]

    def segment_at(self, x):
        """Index of the segment under ``x`` (m); at a joint, the one that starts there.

        Before 0 it is the first segment, past the end the last one."""
        k = np.searchsorted(self.starts, np.asarray(x, dtype=float), side="right") - 1
        return np.clip(k, 0, len(self.segments) - 1)

    def slope_at(self, x):
        """Slope (deg) of the ground under ``x`` (m); float or array like ``x``."""
        slopes = np.array([s for _, s in self.segments])
        out = slopes[self.segment_at(x)]
        return float(out) if np.ndim(out) == 0 else out

    def height_at(self, x):
        """Height (m) of the ground at ``x`` (m), continuous; float or array like ``x``."""
        x = np.asarray(x, dtype=float)
        k = self.segment_at(x)
        out = self.vertices[k, 1] + (x - self.vertices[k, 0]) * self._tan[k]
        return float(out) if out.ndim == 0 else out

    def normal_at(self, x):
        """Upward unit normal (3,) of the ground under ``x`` (m), a scalar."""
        theta = math.radians(self.slope_at(float(x)))
        return np.array([-math.sin(theta), 0.0, math.cos(theta)])


def parse_terrain(text, source="--terrain"):
    """A :class:`Terrain` from ``"LENGTH:SLOPE,LENGTH:SLOPE,..."`` (m, deg).

    Raises
    ------
    InputError
        One line naming ``source`` and what was expected, for anything else.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"got {text!r}; {EXPECTED}", key=source)
    segments = []
    for item in text.split(","):
        parts = item.strip().split(":")
        if len(parts) != 2:
            raise InputError(f"got {item.strip()!r}; {EXPECTED}", key=source)
        try:
            length, slope = float(parts[0]), float(parts[1])
        except ValueError:
            raise InputError(f"got {item.strip()!r}; {EXPECTED}", key=source) from None
        segments.append((length, slope))
    return Terrain(segments, source)


def as_terrain(value, source="--terrain"):
    """A :class:`Terrain` from one, from its text, or from ``[(length, slope), ...]``;
    None stays None."""
    if value is None or isinstance(value, Terrain):
        return value
    if isinstance(value, str):
        return parse_terrain(value, source)
    return Terrain(value, source)

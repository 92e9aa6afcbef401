"""Poincaré analysis of torso inclination (paper Sect. 5.2.3, Figs. 10-11).

The section Σ is the set of states with zero inclination velocity crossed in
one direction (velocity going from positive to negative: the inclination's
maxima).  The returns ``r_n`` are the inclination at successive crossings; the
first-return map ``r_{n+1} = P(r_n)`` is fitted by a straight line on the
returns after a transient, its intersection with the diagonal is the fixed
point ``r*`` and its slope there says whether the fixed point is stable
(``|P'(r*)| < 1``).
"""
import numpy as np


def smooth(x, dt, window_s):
    """Centred moving average over ``window_s`` seconds (edges use what exists)."""
    x = np.asarray(x, dtype=float)
    n = max(1, int(round(window_s / dt)))
    if n <= 1:
        return x.copy()
    kernel = np.ones(n) / n
    num = np.convolve(x, kernel, mode="same")
    den = np.convolve(np.ones_like(x), kernel, mode="same")
    return num / den


def section_returns(t, theta, window_s=0.08, min_gap_s=None):
    """Returns of the inclination on the section of zero velocity (maxima).

    Parameters
    ----------
    t : ndarray
        Time (s), uniform steps.
    theta : ndarray
        Torso inclination (rad).
    window_s : float
        Smoothing window (s) against contact jitter before differentiating.
    min_gap_s : float, optional
        Minimum time between two crossings (s), default 0.15 s (well under half
        the ~0.75 s gait cycle); of crossings closer than that the highest is kept.

    Returns
    -------
    times : ndarray
    r : ndarray
        Inclination (rad) at the crossings.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 3:
        return np.zeros(0), np.zeros(0)
    dt = float(t[1] - t[0])
    th = smooth(theta, dt, window_s)
    v = np.gradient(th, dt)
    idx = np.flatnonzero((v[:-1] > 0) & (v[1:] <= 0)) + 1
    if min_gap_s is None:
        min_gap_s = 0.15
    keep = []
    for i in idx:
        if keep and t[i] - t[keep[-1]] < min_gap_s:
            if th[i] > th[keep[-1]]:
                keep[-1] = i
            continue
        keep.append(i)
    keep = np.array(keep, dtype=int)
    return t[keep], th[keep]


def fixed_point(r, skip_fraction=0.2):
    """Fit the first-return map and find its fixed point.

    Parameters
    ----------
    r : ndarray
        Successive returns.
    skip_fraction : float
        Fraction of the first returns left out of the fit (the transient).

    Returns
    -------
    dict
        ``r_star`` (rad), ``map_slope`` (dimensionless), ``intercept``,
        ``returns`` (number used in the fit), ``residual_sd`` (rad); ``r_star``
        and ``map_slope`` are None with fewer than 4 returns or a slope of 1.
    """
    r = np.asarray(r, dtype=float)
    start = int(len(r) * skip_fraction)
    x, y = r[start:-1], r[start + 1:]
    out = {"r_star": None, "map_slope": None, "intercept": None, "returns": int(len(r)),
           "fitted": int(len(x)), "residual_sd": None}
    if len(x) < 4 or np.ptp(x) == 0:
        return out
    a, b = np.polyfit(x, y, 1)
    out.update(map_slope=float(a), intercept=float(b),
               residual_sd=float(np.std(y - (a * x + b))))
    if abs(1 - a) > 1e-9:
        out["r_star"] = float(b / (1 - a))
    return out


def poincare(t, theta, skip_fraction=0.2, window_s=0.08):
    """Section returns and fixed point of an inclination signal (one call)."""
    times, r = section_returns(t, theta, window_s=window_s)
    fp = fixed_point(r, skip_fraction)
    fp["times"] = times
    fp["r"] = r
    return fp

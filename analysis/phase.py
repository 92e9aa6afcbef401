"""Phase relations between oscillating signals (inter-joint coordination)."""
import numpy as np


def phase_lag_deg(t, x, y):
    """Phase of ``y`` behind ``x`` in degrees (-180..180] at ``x``'s dominant frequency.

    ``t`` is a uniform time grid; both signals are taken without their means.
    A positive value means ``y`` lags ``x``."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float) - np.mean(x)
    y = np.asarray(y, dtype=float) - np.mean(y)
    f = np.fft.rfftfreq(len(x), t[1] - t[0])
    a = np.abs(np.fft.rfft(x))
    a[0] = 0
    e = np.exp(-2j * np.pi * f[a.argmax()] * t)
    return float(np.degrees(np.angle((x @ e) / (y @ e))))

"""The start-up ramp: gait initiation by a rising descending drive.

Over the first ``ramp`` seconds the PF slope control ``alpha_MLR`` of the
joints the ``[startup]`` table names rises linearly from 0 to its value, so the
rhythm's amplitude grows from the posture instead of starting at full swing.
A motor program handing the body back to walking starts it again
(:meth:`StartupRamp.restart`).
"""


class StartupRamp:
    """Scale ``alpha_MLR`` of some PF cells by ``min(1, t / ramp)``.

    Parameters
    ----------
    startup : dict or None
        The parsed ``[startup]`` table: ``ramp`` (s) and ``cells`` (bool mask of
        the PF cells it ramps).  None: no ramp (every method does nothing).
    alpha_mlr : ndarray, shape (n_pf,)
        The PF group's ``alpha_MLR`` (dimensionless), written in place; its
        values now are where the ramp aims.
    control_dt : float
        Control tick (s): the ramp writes until one tick after its end, so the
        full value is set even if no tick falls exactly on ``ramp``.
    """

    def __init__(self, startup, alpha_mlr, control_dt):
        self.startup = startup
        self.alpha_mlr = alpha_mlr
        self.control_dt = control_dt
        self.full = alpha_mlr.copy() if startup is not None else None
        self.t0 = 0.0                      # s, when the ramp began
        self.duration = startup["ramp"] if startup is not None else None

    def aim(self, index, value):
        """Make ``value`` where the ramp takes the cells ``index`` (a slice or an
        index array): a descending control set during the ramp is not overwritten
        on the next tick."""
        if self.startup is not None:
            self.full[index] = value

    def snapshot(self):
        """Where the ramp aims now (for :meth:`restore`), or None without a ramp."""
        return None if self.startup is None else self.full.copy()

    def restore(self, full):
        """Aim where a :meth:`snapshot` says (a motor program handing back)."""
        if self.startup is not None:
            self.full[:] = full

    def restart(self, t, duration=None):
        """Ramp again from 0, from time ``t`` (s), over ``duration`` s (default the
        ``[startup]`` ramp's): gait initiation after a motor program."""
        if self.startup is None:
            return
        self.t0 = t
        self.duration = self.startup["ramp"] if duration is None else duration
        self.step(t)

    def step(self, t):
        """Write ``alpha_MLR`` for time ``t`` (s)."""
        s = self.startup
        if s is not None and t - self.t0 <= self.duration + self.control_dt:
            cells = s["cells"]
            g = min(1.0, (t - self.t0) / self.duration)
            self.alpha_mlr[cells] = g * self.full[cells]

"""The start-up ramp: gait initiation by a rising descending drive.

Over the first ``ramp`` seconds the PF slope control ``alpha_MLR`` of the
joints the ``[startup]`` table names rises linearly from 0 to its value, so the
rhythm's amplitude grows from the posture instead of starting at full swing.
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

    def aim(self, index, value):
        """Make ``value`` where the ramp takes the cells ``index`` (a slice or an
        index array): a descending control set during the ramp is not overwritten
        on the next tick."""
        if self.startup is not None:
            self.full[index] = value

    def step(self, t):
        """Write ``alpha_MLR`` for time ``t`` (s)."""
        s = self.startup
        if s is not None and t <= s["ramp"] + self.control_dt:
            cells = s["cells"]
            g = min(1.0, t / s["ramp"])
            self.alpha_mlr[cells] = g * self.full[cells]

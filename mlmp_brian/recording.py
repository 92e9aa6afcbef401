"""Recording of a closed-loop run: every joint, neuron population, contact and torso signal.

Arrays are preallocated for the whole run (``float32``, one row per control
tick), so memory is fixed when the run starts (about 1 kB per tick for the
12-joint walking network, 25 MB for 250 s) and nothing grows during the run.
The subexpressions PF, MN and the SN outputs rho are sampled by Brian2
``StateMonitor`` objects on the control clock (code generated, not read through
the group in Python).  :meth:`Recorder.save` writes one compressed NumPy
archive (``.npz``, readable with ``numpy.load``), also for a run that stopped
early: it keeps the ticks up to that moment.
"""
import numpy as np

from mlmp_brian.provenance import atomic_path


class Recorder:
    """Fixed-size per-tick recording of a :class:`~mlmp_brian.closed_loop.ClosedLoop`.

    Parameters
    ----------
    loop : ClosedLoop
        The loop (for the sizes and names).
    duration : float
        Planned simulated time (s).
    """

    def __init__(self, loop, duration):
        n = int(round(duration / loop.config.control_dt)) + 2
        J = len(loop.spec.joints)
        nb = len(loop.body.joint_names)
        nt = len(loop.target_names)
        ns = len(loop.cpg.sensors)
        f = np.float32
        self.n = 0
        self.capacity = n
        self.data = {
            "t": np.zeros(n, f),
            "q": np.zeros((n, nb), f),
            "dq": np.zeros((n, nb), f),
            "target": np.zeros((n, nt), f),
            "RG_V": np.zeros((n, 2 * J), f),
            "RG_q": np.zeros((n, 2 * J), f),
            "RG_i_drive": np.zeros((n, 2 * J), f),
            "RG_sigma_f": np.zeros((n, 2 * J), f),
            "RG_sigma_s": np.zeros((n, 2 * J), f),
            "PF_alpha_MLR": np.zeros((n, 2 * J), f),
            "PF_theta_MLR": np.zeros((n, 2 * J), f),
            "JOINT_I_mn": np.zeros((n, J), f),
            "SN_phi": np.zeros((n, ns), f),
            "fsr": np.zeros((n, 2, 4), f),
            "contact": np.zeros((n, 2), np.bool_),
            "torso_rpy": np.zeros((n, 3), f),
            "gyro": np.zeros((n, 3), f),
            "accel": np.zeros((n, 3), f),
            "com": np.zeros((n, 3), f),
            "base_position": np.zeros((n, 3), f),
        }
        rg = loop.cpg.groups["RG"].variables
        self._sigma_f = rg["sigma_f"].get_value()
        self._sigma_s = rg["sigma_s"].get_value()
        pf = loop.cpg.groups["PF"].variables
        self._alpha_mlr = pf["alpha_MLR"].get_value()
        self._theta_mlr = pf["theta_MLR"].get_value()
        self.meta = {
            "body_joint_names": np.array(loop.body.joint_names),
            "target_names": np.array(loop.target_names),
            "cpg_joint_names": np.array(loop.spec.joint_names),
            "sensor_names": np.array([f"{loop.spec.joints[jj].name}:{s.name}"
                                      for jj, s in loop.cpg.sensors]),
            "control_dt": np.array(loop.config.control_dt),
        }
        self._monitors = None

    def monitors(self, loop):
        """Brian2 monitors of the subexpressions (PF, MN, SN rho) on the control clock."""
        from brian2 import StateMonitor, second
        g = loop.cpg.groups
        dt = loop.config.control_dt * second
        self._monitors = {
            "PF": StateMonitor(g["PF"], "PF", record=True, dt=dt, name="rec_pf"),
            "MN": StateMonitor(g["MN"], "MN", record=True, dt=dt, name="rec_mn"),
            "SN_rho": StateMonitor(g["SN"], "rho", record=True, dt=dt, name="rec_sn"),
        }
        return list(self._monitors.values())

    def record(self, loop, s, targets):
        """Store one tick (called from the coupling operation)."""
        k = self.n
        if k >= self.capacity:
            return
        d = self.data
        d["t"][k] = s.time
        d["q"][k] = s.q
        d["dq"][k] = s.dq
        d["target"][k] = targets
        d["RG_V"][k] = loop.V
        d["RG_q"][k] = loop.rg_q
        d["RG_i_drive"][k] = loop.i_drive
        d["RG_sigma_f"][k] = self._sigma_f
        d["RG_sigma_s"][k] = self._sigma_s
        d["PF_alpha_MLR"][k] = self._alpha_mlr
        d["PF_theta_MLR"][k] = self._theta_mlr
        d["JOINT_I_mn"][k] = loop.i_mn
        d["SN_phi"][k] = loop.phi
        d["fsr"][k] = s.fsr
        d["contact"][k] = s.contact
        d["torso_rpy"][k] = s.torso_rpy
        d["gyro"][k] = s.gyro
        d["accel"][k] = s.accel
        d["com"][k] = s.com
        d["base_position"][k] = s.base_position
        self.n += 1

    def finish(self, loop):
        """Copy the monitors' samples (aligned to the recorded ticks)."""
        if self._monitors is None:
            return
        for key, mon in self._monitors.items():
            var = {"PF": "PF", "MN": "MN", "SN_rho": "rho"}[key]
            values = np.asarray(getattr(mon, var), dtype=np.float32).T
            out = np.zeros((self.capacity, values.shape[1]), np.float32)
            m = min(len(values), self.n)
            out[:m] = values[:m]
            self.data[key] = out

    def arrays(self):
        """The recorded ticks as a dict of arrays (views, no copy)."""
        out = {k: v[:self.n] for k, v in self.data.items()}
        out.update(self.meta)
        return out

    def save(self, path):
        """Write the recording as a compressed ``.npz`` (atomically)."""
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **self.arrays())
        return path


def load(path):
    """Read a recording written by :meth:`Recorder.save` into a dict of arrays."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}

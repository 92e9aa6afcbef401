"""Recording of a closed-loop run: every joint, neuron population, contact and torso signal.

Arrays are preallocated for the whole run (``float32``, one row per control
tick), so memory is fixed when the run starts (about 1 kB per tick for the
12-joint walking network, 25 MB for 250 s) and nothing grows during the run.
The subexpressions PF, MN and the SN outputs rho are sampled in the network by
generated code (``build(samples=...)``: a ``<variable>_sample`` array per group,
set once per control tick after the network operation) and copied into the row
of their tick at the start of the next one (:meth:`Recorder.take_samples`).
:meth:`Recorder.save` writes one compressed NumPy archive (``.npz``, readable
with ``numpy.load``), also for a run that stopped early: it keeps the ticks up
to that moment.
"""
import numpy as np

from mlmp_brian.provenance import atomic_path


#: the body readings recorded at every tick: Sensors field -> shape of one reading
BODY_FIELDS = {"fsr": (2, 4), "contact": (2,), "torso_rpy": (3,), "gyro": (3,),
               "accel": (3,), "com": (3,), "base_position": (3,)}
#: the simulator's ground truth recorded at every tick (deg): the slope of the ground
#: under the CoM, for plots and evaluation only -- no part of the loop reads it
TRUTH_FIELD = "true_slope_deg"
#: the network values sampled by generated code: recording key -> (population, variable)
SAMPLED = {"PF": ("PF", "PF"), "MN": ("MN", "MN"), "SN_rho": ("SN", "rho")}


class Recorder:
    """Fixed-size per-tick recording of a closed-loop run.

    Parameters
    ----------
    duration : float
        Planned simulated time (s).
    control_dt : float
        Control tick (s), one row per tick.
    n_body_joints, n_targets : int
        Sizes of the body's joint vector (``q``, ``dq``) and of the targets.
    network : dict
        Name -> array of the network values recorded at every tick (e.g.
        ``{"RG_V": V}``); only their sizes are used here, :meth:`record` takes
        the values.
    meta : dict
        Name -> array stored once (joint and sensor names, the control tick).
    """

    def __init__(self, duration, control_dt, n_body_joints, n_targets, network, meta):
        n = int(round(duration / control_dt)) + 2
        f = np.float32
        self.n = 0
        self.capacity = n
        self.control_dt = control_dt
        self.data = {"t": np.zeros(n, f), "q": np.zeros((n, n_body_joints), f),
                     "dq": np.zeros((n, n_body_joints), f),
                     "target": np.zeros((n, n_targets), f)}
        for key, values in network.items():
            self.data[key] = np.zeros((n,) + np.shape(values), f)
        for key, shape in BODY_FIELDS.items():
            self.data[key] = np.zeros((n,) + shape, np.bool_ if key == "contact" else f)
        self.data[TRUTH_FIELD] = np.full(n, np.nan, f)
        self.meta = dict(meta)
        self._samples = []          # (recorded rows, the network's sample array)
        self._pending = False       # the last recorded row still waits for its samples

    def sample_from(self, groups):
        """Record the :data:`SAMPLED` values from the ``<variable>_sample`` arrays of
        ``groups`` (population name -> Brian2 group, built with
        ``build(samples=SAMPLED.values())``)."""
        for key, (pop, var) in SAMPLED.items():
            values = groups[pop].variables[f"{var}_sample"].get_value()
            self.data[key] = np.zeros((self.capacity, len(values)), np.float32)
            self._samples.append((self.data[key], values))

    def take_samples(self):
        """Copy the network's samples into the last recorded row, if it waits for them.

        Called at the start of every control tick, before anything can stop it (the
        samples of the tick before are then in the network's arrays), and by
        :meth:`finish`."""
        if self._pending:
            k = self.n - 1
            for rows, values in self._samples:
                rows[k] = values
            self._pending = False

    def record(self, sensors, targets, network, true_slope_deg=np.nan):
        """Store one tick: the body's ``sensors`` (time s, joint angles rad, ...),
        the joint ``targets`` (rad), the ``network`` arrays (name -> values, the
        names given at construction) and the true ground slope under the CoM
        (deg; ground truth for plots and evaluation, never fed back)."""
        k = self.n
        if k >= self.capacity:
            return
        d = self.data
        d["t"][k] = sensors.time
        d["q"][k] = sensors.q
        d["dq"][k] = sensors.dq
        d["target"][k] = targets
        for key, values in network.items():
            d[key][k] = values
        for key in BODY_FIELDS:
            d[key][k] = getattr(sensors, key)
        d[TRUTH_FIELD][k] = true_slope_deg
        self.n += 1
        self._pending = bool(self._samples)

    def finish(self):
        """Take the last recorded tick's samples (at the end of a run)."""
        self.take_samples()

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


#: column labels of the recorded arrays whose components are not named in the meta data
_AXES = {"torso_rpy": ("roll", "pitch", "yaw"), "gyro": "xyz", "accel": "xyz", "com": "xyz",
         "base_position": "xyz", "contact": "LR",
         "fsr": [f"{f}:{p}" for f in "LR"
                 for p in ("FrontLeft", "FrontRight", "RearLeft", "RearRight")]}
#: the meta-data array naming the components of a recorded array
_NAMED_BY = {"q": "body_joint_names", "dq": "body_joint_names", "target": "target_names",
             "JOINT_I_mn": "cpg_joint_names", "SN_phi": "sensor_names",
             "SN_rho": "sensor_names", "descending_controls": "descending_control_names"}


def _labels(rec, key, width):
    """One label per component of ``rec[key]`` (after flattening each row)."""
    if key in _AXES:
        return [str(x) for x in _AXES[key]]
    if key in _NAMED_BY and _NAMED_BY[key] in rec:
        return [str(x) for x in rec[_NAMED_BY[key]]]
    joints = [str(x) for x in rec.get("cpg_joint_names", ())]
    if width == 2 * len(joints) and (key.startswith(("RG_", "PF", "MN"))):
        return [f"{j}:{h}" for j in joints for h in "EF"]     # cells 2k (E), 2k+1 (F)
    return [str(k) for k in range(width)]


def to_frame(rec):
    """A recording as a :class:`pandas.DataFrame`: one row per control tick, indexed
    by time ``t`` (s), one column per recorded component, named ``SIGNAL:COMPONENT``
    (e.g. ``q:LHipPitch``, ``RG_V:LHipPitch:E``, ``fsr:L:FrontLeft``, ``torso_rpy:pitch``).

    Values keep their units (docs/python-api.md lists the signals); the meta data
    (names, the control tick) is in ``frame.attrs``.
    """
    import pandas as pd
    n = len(rec["t"])
    columns = {}
    meta = {}
    for key, value in rec.items():
        value = np.asarray(value)
        if key == "t" or value.ndim == 0 or value.dtype.kind in "US" or len(value) != n:
            if key != "t":
                meta[key] = value.tolist()
            continue
        flat = value.reshape(n, -1)
        if flat.shape[1] == 1 and value.ndim == 1:
            columns[key] = flat[:, 0]
            continue
        for label, col in zip(_labels(rec, key, flat.shape[1]), flat.T):
            columns[f"{key}:{label}"] = col
    frame = pd.DataFrame(columns, index=pd.Index(np.asarray(rec["t"]), name="t"))
    frame.attrs.update(meta)
    return frame

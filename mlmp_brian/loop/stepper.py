"""A closed loop run in steps: its one ``Network.run``, paused every few control ticks.

A Gymnasium environment, a notebook or any outer controller needs the loop to
stop every decision interval, look at the robot and change the descending
controls.  Calling Brian2's ``Network.run`` once per interval costs about
0.2 s of preparation per call (it re-creates its code objects and collects
garbage; measured on the walking circuit, 10 ticks of 5 ms each), far more
than the interval itself.  :class:`SteppedRun` keeps the whole run one
``Network.run`` instead: the run goes to a worker thread, and before every
``every``-th tick it hands control back and waits.  Only one of the two
threads runs at any time, so the Brian2 arrays and the PyBullet client are
never touched concurrently.

Example::

    run = SteppedRun(loop, every=10)       # 10 ticks = 0.1 s at the 10 ms tick
    run.start()                            # paused before the first tick
    while run.advance():                   # False once the run has ended
        loop.set_parameter("*AnklePitch.PF.theta_MLR", 0.1)
    run.stop()
"""
import queue
import threading

from mlmp_brian.errors import InputError

_PAUSED, _GO, _STOP, _DONE = "paused", "go", "stop", "done"


class SteppedRun:
    """Run a :class:`~mlmp_brian.closed_loop.ClosedLoop` ``every`` ticks at a time.

    Parameters
    ----------
    loop : ClosedLoop
        A built loop that has not run yet; its ``config.duration`` is the longest
        the run can go.
    every : int
        Control ticks per step (>= 1).

    Attributes
    ----------
    failure : SimulationFailed or None
        Why the run stopped on invalid state (NaN, explosion), once it ended.
    finished : bool
        Whether the run has ended (duration reached, the loop stopped it after a
        fall or a failure, or :meth:`stop`).
    """

    def __init__(self, loop, every):
        if int(every) != every or every < 1:
            raise InputError(f"expected a whole number of ticks >= 1, got {every}", key="every")
        self.loop, self.every = loop, int(every)
        self._to_sim, self._to_env = queue.SimpleQueue(), queue.SimpleQueue()
        self._thread = None
        self._ticks = 0
        self.failure = None
        self.finished = False

    # ------------------------------------------------------------ the worker thread
    def _before_tick(self):
        """In the worker, before each tick: pause every ``every`` ticks; False: stop."""
        if self._ticks % self.every == 0:
            self._to_env.put(_PAUSED)
            if self._to_sim.get() == _STOP:
                self.loop.net.stop()
                return False
        self._ticks += 1
        return True

    def _main(self):
        try:
            self.failure = self.loop.run(before_tick=self._before_tick)
            self._to_env.put(_DONE)
        except BaseException as exc:          # handed to the caller's thread, re-raised there
            self._to_env.put(exc)

    # ------------------------------------------------------------ the caller's side
    def start(self):
        """Start the run; returns when it has paused before its first tick (True)."""
        if self._thread is not None:
            raise RuntimeError("this run has already started")
        self._thread = threading.Thread(target=self._main, name="mlmp-closed-loop", daemon=True)
        self._thread.start()
        return self._wait()

    def advance(self):
        """Run the next ``every`` ticks.

        Returns
        -------
        bool
            True if the run paused again, False if it ended during these ticks.
        """
        if self._thread is None or self.finished:
            raise RuntimeError("the run is not paused (start it first; it may have ended)")
        self._to_sim.put(_GO)
        return self._wait()

    def _wait(self):
        message = self._to_env.get()
        if message == _PAUSED:
            return True
        self._thread.join()
        self.finished = True
        if isinstance(message, BaseException):
            raise message
        return False

    @property
    def ticks(self):
        """Control ticks run so far."""
        return self._ticks

    def stop(self):
        """End a paused run now (the loop's recording keeps the ticks run so far)."""
        if self._thread is not None and not self.finished:
            self._to_sim.put(_STOP)
            self._wait()

"""The MLMP-CPG and the NAO as a Gymnasium environment: the descending level as a policy.

:class:`NaoWalkEnv` wraps the closed loop (:class:`~mlmp_brian.closed_loop.ClosedLoop`)
of a walking scenario.  The network's own descending controller is off: the
policy *is* the descending level.  Every ``decision_interval`` (default 0.1 s,
ten control ticks) the policy sets the descending controls
(:mod:`mlmp_brian.gym.controls`) and gets back the body's sensors and the CPG's
state (:mod:`mlmp_brian.gym.observations`) and a reward
(:mod:`mlmp_brian.gym.rewards`).  The whole episode is one Brian2
``Network.run`` (:class:`~mlmp_brian.loop.stepper.SteppedRun`), so a step costs
what its ticks cost.  docs/gym.md describes every index, option and default.

Example::

    import gymnasium as gym
    import mlmp_brian.gym                       # registers mlmp/NaoWalk-v0
    env = gym.make("mlmp/NaoWalk-v0", max_duration=10.0)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.unwrapped.default_action)
"""
import math
from dataclasses import replace

import gymnasium
import numpy as np
from gymnasium import spaces

from mlmp_brian.errors import InputError
from mlmp_brian.gym.controls import ControlWriter, as_controls, default_controls
from mlmp_brian.gym.observations import Observer, observation_names
from mlmp_brian.gym.rewards import reward_function

#: WalkOptions fields an environment (or ``reset(options=...)``) may set
WALK_FIELDS = ("scenario", "slope", "terrain", "pushes", "phase_resetting", "reflex",
               "sole_spin", "posture_jitter", "network", "settings")


def _walk_options(base, values, source):
    """``base`` WalkOptions with ``values`` replaced (unknown names: InputError)."""
    unknown = sorted(set(values) - set(WALK_FIELDS))
    if unknown:
        raise InputError(f"unknown option {unknown[0]!r}; expected one of "
                         f"{', '.join(WALK_FIELDS)}", source, unknown[0])
    return replace(base, **values)


class NaoWalkEnv(gymnasium.Env):
    """The NAO walking under the MLMP-CPG; actions are descending controls.

    Parameters
    ----------
    scenario : str
        A walking scenario of ``mlmp walk`` (its ground, pushes and network).
    controls : sequence, optional
        The action's components: :class:`~mlmp_brian.gym.controls.Control` or
        ``(key, low, high)``; default :func:`~mlmp_brian.gym.controls.default_controls`.
    decision_interval : float
        Simulated time (s) per step, a multiple of the 10 ms control tick.
    max_duration : float
        Simulated time (s) after which the episode is truncated.
    reward : str or callable
        A name of :data:`~mlmp_brian.gym.rewards.REWARDS` or ``f(before, after, dt)``.
    fall_penalty : float
        Subtracted from the reward of the step that ends in a fall.
    terminate_on_fall : bool
        A fall ends the episode (else it goes on to ``max_duration``).
    observation_noise : float
        Standard deviation of Gaussian noise added to every observation (in each
        index's units), drawn from the environment's seeded generator; the
        network's own sensory neurons read the exact sensors.
    render_mode : {None, 'rgb_array'}
        ``'rgb_array'``: :meth:`render` returns the follow camera's frame.
    camera_size : (int, int)
        Width and height (pixels) of rendered frames.
    **walk
        Any of :data:`WALK_FIELDS` (``slope``, ``terrain``, ``pushes``, ``reflex``,
        ``network``, ``settings`` ...), as :class:`~mlmp_brian.experiments.walk.WalkOptions`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario="flat", controls=None, decision_interval=0.1, max_duration=20.0,
                 reward="forward_speed", fall_penalty=0.0, terminate_on_fall=True,
                 observation_noise=0.0, render_mode=None, camera_size=(240, 180), **walk):
        from mlmp_brian.experiments.walk import WalkOptions
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"unknown render mode {render_mode!r}; expected 'rgb_array' or None",
                             "render_mode")
        for name, value in (("max_duration", max_duration), ("decision_interval",
                                                             decision_interval)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"expected a time > 0 s, got {value!r}", name)
        if not (math.isfinite(observation_noise) and observation_noise >= 0):
            raise InputError(f"expected a noise >= 0, got {observation_noise!r}",
                             "observation_noise")
        self.render_mode, self.camera_size = render_mode, tuple(camera_size)
        self.reward_fn = reward_function(reward)
        self.fall_penalty, self.terminate_on_fall = float(fall_penalty), bool(terminate_on_fall)
        self.observation_noise = float(observation_noise)
        self.max_duration = float(max_duration)
        self._options = _walk_options(WalkOptions(scenario=scenario), walk, "NaoWalkEnv")
        self._prepare(self._options)
        cdt = self._config.control_dt
        self.ticks_per_step = int(round(decision_interval / cdt))
        if self.ticks_per_step < 1 or abs(self.ticks_per_step * cdt - decision_interval) > 1e-9:
            raise InputError(f"expected a multiple of the {cdt} s control tick, got "
                             f"{decision_interval}", "decision_interval")
        self.decision_interval = self.ticks_per_step * cdt
        self.controls = as_controls(default_controls() if controls is None else controls)
        self._check_controls()
        self.control_names = [c.key for c in self.controls]
        self.observation_names = observation_names(self._spec.joint_names)
        self.action_space = spaces.Box(np.array([c.low for c in self.controls], np.float32),
                                       np.array([c.high for c in self.controls], np.float32),
                                       dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(self.observation_names),),
                                            np.float32)
        self.loop = self._run = self._camera = None
        self._done, self._penalised = True, False

    # ------------------------------------------------------------ set-up
    def _prepare(self, options):
        from mlmp_brian.experiments.walk import prepare
        # the policy is the descending level: the network's controller off, so --set may
        # give the controls it would own their starting values
        _, self._spec, config, _ = prepare(replace(options, descending=False))
        self._config = replace(config, descending=False, duration=self.max_duration,
                               schedule=[], video_every=0,
                               stop_after_fall=(config.stop_after_fall if self.terminate_on_fall
                                                else self.max_duration))

    def _check_controls(self):
        from mlmp_brian.loop.schedule import parameter_cells
        from mlmp_brian.network_file import expand_key
        for c in self.controls:
            for k in expand_key(self._spec, c.key, "controls"):
                parameter_cells(self._spec, k, "controls")

    @property
    def spec_network(self):
        """The network (:class:`~mlmp_brian.network.NetworkSpec`) every episode builds."""
        return self._spec

    def loop_config(self, seed):
        """The :class:`~mlmp_brian.closed_loop.LoopConfig` of an episode of ``seed``
        (its descending controller off: the policy sets those controls)."""
        return replace(self._config, seed=int(seed))

    @property
    def default_action(self):
        """The network file's own value of every control, clipped to its bounds.

        With the constant policy that returns it the robot walks exactly the
        scenario's circuit with its descending controller off (the same
        recording, bit for bit; float64, as float32 would round e.g. 0.3437)."""
        if self.loop is None:
            raise RuntimeError("call reset() first: the values are read from the built network")
        return np.clip(self._initial, self.action_space.low.astype(float),
                       self.action_space.high.astype(float))

    # ------------------------------------------------------------ the Gymnasium API
    def reset(self, *, seed=None, options=None):
        """Start an episode: a new body and network, paused before the first tick.

        ``options``: any of :data:`WALK_FIELDS` for this episode and those after it
        (e.g. ``{"slope": 6.0}``).  The loop's seed (initial RG state, posture
        jitter) is ``seed``, or drawn from the environment's generator."""
        from mlmp_brian.closed_loop import ClosedLoop
        from mlmp_brian.loop.stepper import SteppedRun
        super().reset(seed=seed)
        self._close_episode()
        if options:
            self._options = _walk_options(self._options, dict(options), "reset options")
            self._prepare(self._options)
            self._check_controls()
        loop_seed = int(seed) if seed is not None else int(self.np_random.integers(2 ** 31))
        self.loop = ClosedLoop(self._spec, self.loop_config(loop_seed))
        self._writer = ControlWriter(self.loop, self.controls)
        self._initial = self._writer.current()
        self._observer = Observer(self.loop)
        self._run = SteppedRun(self.loop, self.ticks_per_step)
        self._run.start()
        self._done = False
        if self.render_mode == "rgb_array":
            from mlmp_brian.camera import FollowCamera
            self._camera = FollowCamera(self.loop.body, *self.camera_size)
        return self._observe(), {"time_s": self.loop.body.time, "seed": loop_seed,
                                 "control_names": list(self.control_names),
                                 "observation_names": list(self.observation_names)}

    def step(self, action):
        """Set the descending controls (clipped to the bounds), run one decision interval."""
        if self._done:
            raise RuntimeError("the episode has ended (or not started): call reset()")
        loop = self.loop
        before = loop.last
        written = self._writer.write(action)
        running = self._run.advance()
        after = loop.last
        reward = self.reward_fn(before, after, max(after.time - before.time, 1e-12))
        fell = loop.fell_at is not None
        failure = loop.failure
        terminated = failure is not None or (fell and self.terminate_on_fall)
        truncated = not terminated and not running
        if fell and not self._penalised:
            reward -= self.fall_penalty
            self._penalised = True
        if terminated or truncated:
            self._done = True
            self._run.stop()
        info = {"time_s": after.time, "fell": fell, "fall_time_s": loop.fell_at,
                "distance_m": float(after.com[0] - loop.first.com[0]),
                "action": written.astype(np.float32)}
        if failure is not None:
            info["failure"] = failure.reason
        return self._observe(), float(reward), terminated, truncated, info

    def _observe(self):
        obs = self._observer(self.loop.last)
        if self.observation_noise:
            obs = obs + self.np_random.normal(0.0, self.observation_noise, obs.shape)
        return obs.astype(np.float32)

    def render(self):
        """The follow camera's RGB frame (height, width, 3) uint8, or None."""
        if self.render_mode != "rgb_array" or self._camera is None:
            return None
        return self._camera.render()

    def recording(self):
        """The episode's recording (as ``recording.npz``: every tick's joints, neurons,
        contacts and torso; :mod:`mlmp_brian.recording`); complete once it has ended."""
        if self.loop is None:
            raise RuntimeError("no episode yet: call reset()")
        return self.loop.recorder.arrays()

    # ------------------------------------------------------------ the end
    def _close_episode(self):
        if self._run is not None:
            self._run.stop()
        if self.loop is not None:
            self.loop.close()
        self.loop = self._run = self._camera = None
        self._penalised = False
        self._done = True

    def close(self):
        """End the episode and free the body (safe to call twice)."""
        self._close_episode()

    def __del__(self):
        try:
            self._close_episode()
        except Exception:       # interpreter shutdown: the modules may be gone
            pass


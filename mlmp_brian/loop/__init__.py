"""The closed loop's parts, each a small class with one job and a ``step``.

- :mod:`~mlmp_brian.loop.sensor_map`: body sensors -> the SN layer's ``phi``;
- :mod:`~mlmp_brian.loop.motor_map`: the JOINT layer's angles -> NAO joint targets;
- :mod:`~mlmp_brian.loop.phase_reset`: landings -> reset pulses (Sect. 4.3);
- :mod:`~mlmp_brian.loop.programs`: motor programs and their triggers (Sect. 5.3);
- :mod:`~mlmp_brian.loop.startup`: the start-up ramp of ``alpha_MLR``;
- :mod:`~mlmp_brian.loop.schedule`: the descending-control schedule (``--at``);
- :mod:`~mlmp_brian.loop.pulses`: injected-current pulses (also of open-loop runs);
- :mod:`~mlmp_brian.loop.checks`: NaN, exploding body, diverging membrane.

:class:`mlmp_brian.closed_loop.ClosedLoop` assembles them; none imports PyBullet
(the body owns it) and the parts work on plain arrays, so each is tested alone.
"""

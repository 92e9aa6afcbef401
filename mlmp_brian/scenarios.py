"""The walking scenarios of ``mlmp walk --scenario NAME`` (paper Sect. 4.3 and 5).

A scenario is a set of defaults for a closed-loop run; every field can be
overridden from the command line.  The paper's values are kept where they
apply to our body, and where they must be scaled the field says how.
"""
from dataclasses import dataclass, field

from mlmp_brian.errors import InputError

#: the paper's uphill slope (Sect. 5.2.2)
UPHILL_SLOPE_DEG = 11.0
#: the course scenario's ground: (length m, slope deg) segments, written as --terrain takes them
COURSE_TERRAIN = "1.5:0,1.5:11,1:0,1.5:-8,2:0"
#: Fig. 8: 10 N on a 22 kg biped, held for a whole step
PAPER_PHASE_RESET_FORCE_N = 10.0
PAPER_PHASE_RESET_MASS_KG = 22.0


@dataclass
class Scenario:
    """Defaults of one scenario.

    Attributes
    ----------
    name, description : str
    network : str
        Network file (a shipped name or a path).
    duration : float
        Simulated time (s).
    slope_deg : float
        Ground slope (deg; positive uphill along the walking direction).
    terrain : str, optional
        Ground of segments ``"LENGTH:SLOPE,..."`` (m, deg; :mod:`mlmp_brian.terrain`)
        instead of the infinite plane of ``slope_deg``.
    pushes : list of tuple
        ``(force N, duration s, start s, direction deg)``.
    balls : list of tuple
        ``(mass kg, speed m/s, release s, direction deg)`` thrown at the torso.
    phase_resetting, reflex : bool
        Phase resetting at foot landing (Sect. 4.3); the accelerometer-triggered
        recovery motor program (Sect. 5.3).
    descending : bool
        Run the network's descending controller (slope and speed); off, the
        descending controls stay the network file's.
    poincare : bool
        Add the Poincaré analysis of torso inclination to the summary.
    compare_phase_resetting : bool
        Run twice, with and without phase resetting (Fig. 8).
    push_step : bool
        The push lasts one step (its duration is set from the gait period).
    """

    name: str
    description: str
    network: str = "nao_walking"
    duration: float = 20.0
    slope_deg: float = 0.0
    terrain: str = None
    pushes: list = field(default_factory=list)
    balls: list = field(default_factory=list)
    phase_resetting: bool = True
    reflex: bool = True
    descending: bool = True
    poincare: bool = False
    compare_phase_resetting: bool = False
    settings: dict = field(default_factory=dict)


def phase_reset_force(mass_kg):
    """Fig. 8's push scaled to a robot of ``mass_kg``: the same force per kilogram."""
    return PAPER_PHASE_RESET_FORCE_N * mass_kg / PAPER_PHASE_RESET_MASS_KG


# Every scenario runs the one walking circuit, nao_walking (docs/circuits/nao_walking.md):
# they differ in the ground, the pushes and the run, and the circuit's descending
# controller adapts it to them.  --network chooses any circuit for any scenario.
SCENARIOS = {
    "flat": Scenario("flat", "walking on flat ground (paper Sect. 5.2.1: 0.1 m/s, 7 cm steps)"),
    "uphill": Scenario("uphill", "walking up an 11 deg slope; the descending controller sets "
                       "the ankle modulation from the slope it senses (the paper's alpha_MLR "
                       "= -0.2, theta_MLR = 0.15; Sect. 5.2.2)", duration=60.0,
                       slope_deg=UPHILL_SLOPE_DEG),
    "downhill": Scenario("downhill", "walking down an 8 deg slope (extension dominates the "
                         "ankles)", duration=60.0, slope_deg=-8.0),
    "long": Scenario("long", "250 s on flat ground and the Poincaré analysis of torso "
                     "inclination (Sect. 5.2.3, Figs. 10-11)", duration=250.0, poincare=True),
    "push": Scenario("push", "a 34 N push for 0.1 s at t = 9 s from behind; the accelerometer "
                     "switches to the recovery motor program (Sect. 5.3, Fig. 12)",
                     duration=15.0, pushes=[(34.0, 0.1, 9.0, 0.0)]),
    "phase-reset": Scenario("phase-reset", "Fig. 8: the same push held for a whole step, with "
                            "and without phase resetting (force scaled by mass from 10 N on "
                            "22 kg)", duration=12.0, compare_phase_resetting=True, reflex=False),
    "course": Scenario("course", "a course of segments: 1.5 m flat, 1.5 m up 11 deg, 1 m flat, "
                       "1.5 m down 8 deg, 2 m flat; summary.json says whether the CoM passed "
                       "the last segment's start", duration=150.0, terrain=COURSE_TERRAIN),
}
#: other names accepted for a scenario
ALIASES = {"walk": "flat"}


def get_scenario(name):
    """The :class:`Scenario` called ``name`` (a copy; InputError if unknown)."""
    import copy
    key = ALIASES.get(name, name)
    if key not in SCENARIOS:
        raise InputError(f"unknown scenario {name!r}; expected one of {', '.join(SCENARIOS)}",
                         key="--scenario")
    return copy.deepcopy(SCENARIOS[key])

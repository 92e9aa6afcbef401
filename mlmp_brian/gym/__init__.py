"""The MLMP-CPG walking the NAO as a Gymnasium environment (``pip install 'mlmp-brian[gym]'``).

Importing this package registers ``mlmp/NaoWalk-v0``
(:class:`~mlmp_brian.gym.env.NaoWalkEnv`)::

    import gymnasium as gym
    import mlmp_brian.gym
    env = gym.make("mlmp/NaoWalk-v0")

or without the import: ``gym.make("mlmp_brian.gym:mlmp/NaoWalk-v0")``.  See docs/gym.md.
"""
try:
    import gymnasium
except ImportError as exc:      # the optional extra is missing
    raise ImportError("the Gymnasium environment needs the 'gym' extra: "
                      "pip install 'mlmp-brian[gym]'") from exc

from mlmp_brian.gym.controls import Control, default_controls  # noqa: F401 (API)
from mlmp_brian.gym.env import NaoWalkEnv  # noqa: F401 (API)

ENV_ID = "mlmp/NaoWalk-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="mlmp_brian.gym.env:NaoWalkEnv")

"""The learning layer: the traffic MDP of the paper's appendix D as a Gymnasium environment.

Importing the package registers ``LayeredTraffic-v0`` (``gymnasium.make("LayeredTraffic-v0")``).
"""

import gymnasium

gymnasium.register(id="LayeredTraffic-v0", entry_point="learn.mdp.env:LayeredTrafficEnv")

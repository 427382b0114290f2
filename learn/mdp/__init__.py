"""The traffic MDP of the paper's appendix D: layout, dynamics, initial states, the Gymnasium env and
vector env, their wrappers (features, runtime shield) and the rollout loop, episodes, pictures.
Imports neither ``learn.data`` nor ``learn.algo``."""

"""The traffic MDP of the paper's appendix D: layout, dynamics, initial states, the Gymnasium env and
vector env, episodes, pictures. Imports neither ``learn.data`` nor ``learn.algo``."""

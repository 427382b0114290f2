"""Expert data (section 6): solver episodes of the MDP, the dataset directory and its file format,
the complete feasibility check, the scripted stand-in. Imports ``learn.mdp``, never ``learn.algo``."""

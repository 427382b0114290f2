"""The learning algorithms (section 6, appendix E): TD3 and TD3BC, the replay buffer, training,
policies and their export, evaluation, plots. Imports ``learn.mdp`` and, of ``learn.data``, only
the file format (``learn.data.dataset_format``)."""

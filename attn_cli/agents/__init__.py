"""Learning agents: the ATTN network, Deep ADFQ, DQN and Double DQN.

- :mod:`network`: the CNN + MLP Q-network (mean and -log sigma heads for Deep ADFQ);
- :mod:`adfq`: the closed-form ADFQ posterior update;
- :mod:`replay`: the replay buffer (optionally prioritized);
- :mod:`train`: the training loop behind ``attn train``;
- :mod:`checkpoint`: safe, atomic checkpoint files;
- :mod:`policy`: trained networks as evaluation agents (``agent=attn|dqn|ddqn``);
- :mod:`ship`: copying a finished run into the models the package ships.
"""

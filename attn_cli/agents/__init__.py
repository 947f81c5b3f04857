"""Learning agents: the ATTN network, Deep ADFQ, DQN and Double DQN.

- :mod:`network`: the CNN + MLP Q-network (mean and -log sigma heads for Deep ADFQ);
- :mod:`adfq`: the closed-form ADFQ posterior update;
- :mod:`replay`: the replay buffer (optionally prioritized);
- :mod:`losses`: the loss of each algorithm (Deep ADFQ, DQN, Double DQN);
- :mod:`train`: the training loop;
- :mod:`logs`: progress.csv, eval.csv and TensorBoard;
- :mod:`validation`: model selection on fixed validation episodes, through the evaluation code;
- :mod:`run`: the ``attn train`` job (run folders, resume);
- :mod:`report`: ``attn train aggregate`` (tables, learning curves, held-out evaluation);
- :mod:`checkpoint`: safe, atomic checkpoint files;
- :mod:`ship`: copying a finished run into the models the package ships.
"""

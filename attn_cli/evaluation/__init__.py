"""The paper's evaluation (``attn eval``): its tasks and their fixed episode sets, the metrics,
the job runner and sweeps, and the tables and figures made from them.

- ``tasks``: the evaluation tasks (in sight, navigation, discovery, two targets);
- ``blocks``: the paper's 16 configurations, by block;
- ``episodes``: the stored sets of fixed episodes, generated from their seeds;
- ``metrics``: J̄, resilience η, discovery, collisions, per episode;
- ``runner``: one evaluation job (``attn eval``), resumable; ``sweep``: ``attn eval sweep``;
- ``aggregate``, ``figures``, ``robust``: the tables, the paper's figures, IQM and bootstrap.
"""

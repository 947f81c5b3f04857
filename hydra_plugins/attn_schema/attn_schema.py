"""The schemas behind attn's YAML: the dataclasses hold every default once, and this module
(found by Hydra's plugin scan, so any composition sees it) serves their defaults to Hydra
under the group ``schema``:

- ``schema/learner``: a learning agent's hyperparameters (``attn_cli.agents.config.AgentConfig``),
  pulled in by ``conf/agent/attn.yaml``;
- ``schema/ppo``: PPO's hyperparameters (``attn_cli.agents.ppo_config.PPOConfig``), pulled
  in by ``conf/agent/ppo.yaml``;
- ``schema/train_run``: a training run's settings (``RunConfig``), pulled in by
  ``conf/train.yaml``;
- ``schema/episode``: the per-episode parameters (``attn_cli.env.params.EpisodeParams``),
  pulled in by ``conf/env/default.yaml``; ``schema/task_episode`` the same without
  ``frozen`` (evaluation always freezes), pulled in by every ``conf/task/*.yaml``.

The nodes hold plain values, not typed fields: the dataclasses validate when a job starts, so
an error names the key, the value and what is allowed (and exits 2), as for every attn key.
YAML files only choose and override.

Every agent of the registry (``attn_cli.policies.registry.AGENTS``) without its own
``conf/agent/<name>.yaml`` gets a node ``agent/<name>`` holding just its name, so that a new
agent is one registry entry (its constructor's defaults are its configuration).
"""

# No `from __future__ import annotations`: Hydra imports plugins without registering the
# module (see attn_sweeper.py).
import dataclasses

from hydra.core.config_store import ConfigStore


def _defaults(cls) -> dict:
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            v = f.default
        elif f.default_factory is not dataclasses.MISSING:
            v = f.default_factory()
        else:
            continue
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def register() -> None:
    from attn_cli.agents.config import AgentConfig, RunConfig
    from attn_cli.agents.ppo_config import PPOConfig
    from attn_cli.env.params import EpisodeParams

    cs = ConfigStore.instance()
    cs.store(group="schema", name="learner", node=_defaults(AgentConfig), provider="attn")
    cs.store(group="schema", name="ppo", node=_defaults(PPOConfig), provider="attn")
    cs.store(group="schema", name="train_run", node=_defaults(RunConfig), provider="attn")
    episode = _defaults(EpisodeParams)
    cs.store(group="schema", name="episode", node=episode, provider="attn")
    task = {k: v for k, v in episode.items() if k != "frozen"}
    cs.store(group="schema", name="task_episode", node=task, provider="attn")

    from attn_cli.config import config_dir
    from attn_cli.policies.registry import AGENTS

    for name in AGENTS:
        if not (config_dir() / "agent" / f"{name}.yaml").is_file():
            cs.store(group="agent", name=name, node={"name": name}, provider="attn")


register()

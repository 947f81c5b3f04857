"""attn: a fast, faithful reimplementation of ATTN (Active Tracking Target Network).

Importing the package registers the Gymnasium environment ``attn/TargetTracking-v0``.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "attn/TargetTracking-v0"

if ENV_ID not in registry:
    # Truncation at ``episode_length`` (default 100) is done by the env itself, so that a
    # user-set length is not cut short by a TimeLimit wrapper.
    register(
        id=ENV_ID,
        entry_point="attn_cli.env.tracking_env:TargetTrackingEnv",
        # gymnasium.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point"):
        # the native batched env (attn_cli.env.vector_env).
        vector_entry_point="attn_cli.env.vector_env:make_vector_env",
    )

MAX_DIRNAME = 200  # bytes; file systems refuse names over 255


def job_dirname(overrides: str) -> str:
    """A sweep job's folder name from its overrides (Hydra's ``override_dirname``): a path value
    (episode_set=/a/b.npz) must not turn into nested folders, and a long recipe (make
    train-models) must not exceed the file system's 255 bytes: its middle is replaced by a
    digest of the whole, so that the same overrides always name the same folder (resume=auto).
    """
    name = str(overrides).replace("/", "_")
    raw = name.encode()
    if len(raw) <= MAX_DIRNAME:
        return name
    import hashlib

    digest = hashlib.sha256(raw).hexdigest()[:12]
    keep = (MAX_DIRNAME - len(digest) - 2) // 2
    head = raw[:keep].decode(errors="ignore")
    tail = raw[-keep:].decode(errors="ignore")
    return f"{head}~{digest}~{tail}"


try:
    from omegaconf import OmegaConf

    # Job folder names come from the overrides (job_dirname).
    OmegaConf.register_new_resolver("attn_dirname", job_dirname, replace=True)
except ImportError:  # pragma: no cover - omegaconf is a dependency
    pass

__all__ = ["ENV_ID", "__version__"]

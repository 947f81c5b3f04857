"""Left-right mirror of an observation and its action, for data augmentation.

Reflecting the world in the robot's heading axis maps a state to another plausible one: the
five egocentric patches (ahead, left, right, far ahead, behind; ``TargetTrackingEnv``'s
``PATCH_CORNERS``) reflect laterally, so the left and right patches swap, every patch's
lateral axis (the last) reverses, each bearing and bearing rate changes sign, and a turn to
the left becomes a turn to the right (action ``3 i + j`` becomes ``3 i + 2 - j``, since
omega = (pi/2, 0, -pi/2)[j]). Ranges, range rates, log det, the observed flag and the
collision flag do not change; so does the closest obstacle's "none in view" code
(o_r, o_alpha) = (sensor range, pi).

The reflection is near-exact, not exact: the sensor's fan of rays is slightly asymmetric
(-1.0472 to +1.0028 rad, as in the reference), the map grid's cell boundaries do not reflect
with the robot, and the reference's range-rate formula takes its straight-line branch for any
negative omega. ``tests/test_augment.py`` bounds the mismatch on simulated episodes.
"""

from __future__ import annotations

import numpy as np
import torch

PATCH_ORDER = (0, 2, 1, 3, 4)  # ahead, left, right, far ahead, behind -> left and right swap


def feature_signs(num_features: int) -> np.ndarray:
    """Per feature, -1 where the mirror negates it (bearings and bearing rates: per target
    alpha and alpha_dot, then the closest obstacle's o_alpha), else +1; a trailing collision
    flag (``num_features`` = 6 N + 3) is kept."""
    num_targets = (num_features - 2) // 6
    signs = np.ones(num_features, dtype=np.float32)
    for t in range(num_targets):
        signs[6 * t + 1] = signs[6 * t + 3] = -1.0
    signs[6 * num_targets + 1] = -1.0
    return signs


def action_mirror(num_actions: int = 12) -> np.ndarray:
    """The mirrored action of each action: 3 i + j -> 3 i + 2 - j."""
    if num_actions % 3:
        raise ValueError(f"num_actions={num_actions}: the mirror needs 3 angular speeds each")
    a = np.arange(num_actions)
    return 3 * (a // 3) + 2 - a % 3


NO_OBSTACLE_BEARING = np.float32(np.pi) - 1e-6  # a hit lies within the fan, |o_alpha| <= fov/2


def _no_obstacle(features, num_features: int):
    """Where the closest-obstacle bearing holds the environment's "none in view" code, pi."""
    col = 6 * ((num_features - 2) // 6) + 1
    return features[..., col] >= NO_OBSTACLE_BEARING, col


def reflect(
    maps: torch.Tensor,
    features: torch.Tensor,
    flip: torch.Tensor,
    signs: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``maps`` (B, 5, K, K) and ``features`` (B, F) with the rows where ``flip`` (B,) bool
    is true mirrored (new tensors); ``signs``: ``feature_signs(F)`` as a tensor, if at hand."""
    if signs is None:
        signs = torch.from_numpy(feature_signs(features.shape[-1]))
    maps = torch.where(flip.view(-1, 1, 1, 1), maps[:, list(PATCH_ORDER)].flip(-1), maps)
    none, col = _no_obstacle(features, features.shape[-1])
    signs = signs.expand_as(features).clone()
    signs[none, col] = 1.0
    return maps, torch.where(flip.view(-1, 1), features * signs, features)


def mirror_numpy(maps: np.ndarray, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One observation's or a batch's mirror (maps (..., 5, K, K), features (..., F)), as
    numpy arrays: :func:`reflect` on every row."""
    m, f = np.asarray(maps), np.asarray(features)
    rows = torch.from_numpy(np.ascontiguousarray(f.reshape(-1, f.shape[-1])))
    grids = torch.from_numpy(np.ascontiguousarray(m.reshape(-1, *m.shape[-3:])))
    rm, rf = reflect(grids, rows, torch.ones(len(rows), dtype=torch.bool))
    return rm.numpy().reshape(m.shape), rf.numpy().reshape(f.shape)


class Mirror:
    """Mirrors a random share of a training batch (torch tensors; returns new ones)."""

    def __init__(self, num_features: int, num_actions: int, share: float = 0.5) -> None:
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"mirror share={share!r} must be in [0, 1]")
        self.signs = torch.from_numpy(feature_signs(num_features))
        self.actions = torch.from_numpy(action_mirror(num_actions))
        self.share = share

    def __call__(
        self,
        maps: torch.Tensor,
        features: torch.Tensor,
        actions: torch.Tensor,
        flip: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``maps`` (B, 5, K, K), ``features`` (B, F) and ``actions`` (B,) with the rows where
        ``flip`` (B,) bool is true mirrored; actions < 0 (no label) stay as they are."""
        maps, features = reflect(maps, features, flip, self.signs)
        mirrored = self.actions[actions.clamp(min=0)]
        actions = torch.where(flip & (actions >= 0), mirrored, actions)
        return maps, features, actions

    def action_sets(self, sets: torch.Tensor, flip: torch.Tensor) -> torch.Tensor:
        """Per-action rows (B, A), e.g. which actions collide, with the rows where ``flip``
        is true mirrored: entry a moves to the mirrored action's place."""
        return torch.where(flip.view(-1, 1), sets[:, self.actions], sets)

    def draw(self, batch: int, rng: np.random.Generator) -> torch.Tensor:
        """Which rows of a batch of ``batch`` to mirror, from ``rng``."""
        return torch.from_numpy(rng.random(batch) < self.share)

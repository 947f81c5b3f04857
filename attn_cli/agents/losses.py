"""The loss of each learning algorithm on one replay batch: Deep ADFQ, DQN and Double DQN.

Each takes the online and target networks and a batch as tensors, and returns the per-sample
loss (before the importance weights), the per-sample TD error that sets the new priorities,
and statistics for the logs, among them ``delta``: the signed per-sample error of the mean Q,
target minus prediction (value-based reward centering moves r_bar with it). Adding an
algorithm is one function here and its entry in ``LOSSES``.

Deep ADFQ (the ADFQ paper's deep variant, as coco66/ADFQ `deep_adfq/build_graph.py` trains it):
the online network's mean and -log sigma of Q(s, a) regress onto the ADFQ posterior computed
(float64, no gradient) from the *target* network's beliefs at s and s', with a Huber loss on
each. DQN and Double DQN: a Huber loss on the one-step (or n-step) TD error.

Advantage learning (Bellemare et al., "Increasing the Action Gap", AAAI 2016), for every
algorithm when ``agent.advantage_learning`` = alpha > 0: the target of Q(s, a) is lowered by
alpha (max_b Q-(s, b) - Q-(s, a)), the target network's gap at s. The greedy action is unchanged
at the fixed point and the others fall 1/(1 - alpha) times further below it, so the ranking
of actions is harder for estimation noise to overturn.

Learning from demonstrations (DQfD, Hester et al., "Deep Q-learning from Demonstrations",
AAAI 2018), for every algorithm when ``agent.demo_margin`` > 0: the large-margin loss
:func:`large_margin` on the transitions a teacher acted, added by the training loop; or, by
``agent.demo_loss``, one of its two variants in ``DEMO_LOSSES`` that push every other action
below the teacher's, not only the best of them: a hinge per action, or the cross-entropy of
the softmax over Q with the margin added to the other actions (the smooth maximum in place
of DQfD's maximum).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from attn_cli.agents.adfq import posterior_adfq
from attn_cli.agents.config import AgentConfig
from attn_cli.agents.network import QNetwork


def huber(x: torch.Tensor) -> torch.Tensor:
    """Huber loss with delta = 1: x^2/2 for |x| < 1, |x| - 1/2 beyond."""
    return F.smooth_l1_loss(x, torch.zeros_like(x), reduction="none", beta=1.0)


def clip_grad_per_tensor(params, max_norm: float) -> None:
    """Rescale each parameter's gradient to L2 norm <= max_norm (not a global-norm clip)."""
    for p in params:
        if p.grad is not None:
            n = float(p.grad.norm())
            if n > max_norm:
                p.grad.mul_(max_norm / n)


@dataclass
class Batch:
    """A replay batch as tensors; ``discounts`` is gamma**n per transition (float64)."""

    maps: torch.Tensor
    features: torch.Tensor
    next_maps: torch.Tensor
    next_features: torch.Tensor
    actions: torch.Tensor
    rewards: np.ndarray
    dones: np.ndarray
    discounts: np.ndarray

    @classmethod
    def from_replay(cls, b: dict[str, np.ndarray], gamma: float) -> Batch:
        return cls(
            maps=torch.from_numpy(b["maps"]),
            features=torch.from_numpy(b["features"]),
            next_maps=torch.from_numpy(b["next_maps"]),
            next_features=torch.from_numpy(b["next_features"]),
            actions=torch.from_numpy(b["actions"]),
            rewards=b["rewards"],
            dones=b["dones"],
            discounts=gamma ** b["horizons"].astype(np.float64),
        )


LossOut = tuple[torch.Tensor, torch.Tensor, dict[str, float]]


def rho_bounds(agent: AgentConfig) -> tuple[float, float]:
    """The clip range of rho = -log sigma: sigma in [sqrt(varth), sd_max]."""
    return -math.log(agent.sd_max), -0.5 * math.log(agent.varth)


def split_rho(out: torch.Tensor, num_actions: int, rho_lo: float, rho_hi: float):
    """(mean, rho) of a Deep ADFQ output, rho = -log sigma clipped to [rho_lo, rho_hi]."""
    return out[:, :num_actions], out[:, num_actions:].clamp(rho_lo, rho_hi)


def action_gap(q_s: torch.Tensor, actions: torch.Tensor) -> np.ndarray:
    """max_b q(s, b) - q(s, a) per row (float64), the advantage-learning correction's size."""
    rows = torch.arange(len(actions))
    return (q_s.max(dim=1).values - q_s[rows, actions]).double().numpy()


# A demonstration margin: one for every row and action, or a (B, A) tensor of them
# (agent.collision_margin widens it where an action would collide).
Margin = float | torch.Tensor


def _lifted(q: torch.Tensor, actions: torch.Tensor, margin: Margin):
    """q(s, a) + margin [a != a_E] and q(s, a_E), row by row (a_E = ``actions``)."""
    rows = torch.arange(len(actions))
    lifted = q + margin
    lifted[rows, actions] = q[rows, actions]
    return lifted, q[rows, actions]


def large_margin(q: torch.Tensor, actions: torch.Tensor, margin: Margin) -> torch.Tensor:
    """DQfD's supervised loss per row: max_a [q(s, a) + margin [a != a_E]] - q(s, a_E), with
    a_E = ``actions``. Zero once the demonstrated action leads every other by ``margin``."""
    lifted, q_e = _lifted(q, actions, margin)
    return lifted.max(dim=1).values - q_e


def hinge_every(q: torch.Tensor, actions: torch.Tensor, margin: Margin) -> torch.Tensor:
    """sum over a != a_E of max(0, q(s, a) + margin - q(s, a_E)) per row: every action that
    does not trail the demonstrated one by ``margin`` is pushed down, not only the best."""
    rows = torch.arange(len(actions))
    others = torch.ones_like(q)
    others[rows, actions] = 0.0
    return (others * F.relu(q + margin - q[rows, actions].unsqueeze(1))).sum(dim=1)


def margin_cross_entropy(q: torch.Tensor, actions: torch.Tensor, margin: Margin) -> torch.Tensor:
    """log sum_a exp(q(s, a) + margin [a != a_E]) - q(s, a_E) per row: the cross-entropy of the
    softmax over Q with the margin added to the other actions, DQfD's maximum made smooth
    (always above it, by at most log of the number of actions)."""
    lifted, q_e = _lifted(q, actions, margin)
    return torch.logsumexp(lifted, dim=1) - q_e


# agent.demo_loss -> the per-row demonstration loss (q, teacher actions, margin)
DEMO_LOSSES: dict[str, Callable[[torch.Tensor, torch.Tensor, Margin], torch.Tensor]] = {
    "margin": large_margin,
    "hinge": hinge_every,
    "cross_entropy": margin_cross_entropy,
}


def adfq_loss(
    online: QNetwork, target: QNetwork, b: Batch, agent: AgentConfig, out: torch.Tensor
) -> LossOut:
    """Deep ADFQ: Huber on the mean error plus Huber on the -log sigma error, equal weights."""
    A = online.num_actions
    rho_lo, rho_hi = rho_bounds(agent)
    B = len(b.actions)
    rows = torch.arange(B)
    with torch.no_grad():
        tout = target(torch.cat([b.maps, b.next_maps]), torch.cat([b.features, b.next_features]))
        t_mu, t_rho = split_rho(tout.double(), A, rho_lo, rho_hi)
        prior_mu = t_mu[:B][rows, b.actions].numpy()
        prior_var = torch.exp(-2.0 * t_rho[:B][rows, b.actions]).numpy()
        next_mu = t_mu[B:].numpy()
        next_var = torch.exp(-2.0 * t_rho[B:]).numpy()
    rewards = b.rewards
    if agent.advantage_learning > 0:
        # On the observed target r + gamma max Q(s', .), not on the posterior: ADFQ moves only
        # part of the way to its target, and a correction of the posterior would be amplified
        # by the inverse of that fraction.
        rewards = rewards - agent.advantage_learning * action_gap(t_mu[:B], b.actions)
    mu_new, var_new = posterior_adfq(
        prior_mu,
        prior_var,
        next_mu,
        next_var,
        rewards,
        b.discounts,
        done=b.dones,
        noise=agent.noise,
        var_floor=agent.varth,
    )
    mu_pred, rho_pred = split_rho(out, A, rho_lo, rho_hi)
    e_mu = mu_pred[rows, b.actions] - torch.from_numpy(mu_new).float()
    e_rho = rho_pred[rows, b.actions] + 0.5 * torch.from_numpy(np.log(var_new)).float()
    per_sample = huber(e_mu) + huber(e_rho)
    td = (e_mu.abs() + e_rho.abs()).detach()
    stats = {
        "sigma_mean": float(torch.exp(-rho_pred.detach()).mean()),
        "q_mean": float(mu_pred.detach().mean()),
        "delta": -e_mu.detach().double().numpy(),
    }
    return per_sample, td, stats


def _td_loss(
    online: QNetwork,
    target: QNetwork,
    b: Batch,
    agent: AgentConfig,
    out: torch.Tensor,
    double: bool,
) -> LossOut:
    B = len(b.actions)
    rows = torch.arange(B)
    alpha = agent.advantage_learning
    with torch.no_grad():
        if alpha > 0:  # one forward pass of the target network on s and s'
            q_both = target(
                torch.cat([b.maps, b.next_maps]), torch.cat([b.features, b.next_features])
            )
            q_s, q_next = q_both[:B], q_both[B:]
        else:
            q_next = target(b.next_maps, b.next_features)
        if double:  # the online network picks the action, the target network values it
            a_star = online(b.next_maps, b.next_features).argmax(dim=1)
        else:
            a_star = q_next.argmax(dim=1)
        y = (
            torch.from_numpy(b.rewards)
            + torch.from_numpy(b.discounts).float()
            * (1.0 - torch.from_numpy(b.dones))
            * q_next[rows, a_star]
        )
        if alpha > 0:
            y = y - alpha * torch.from_numpy(action_gap(q_s, b.actions)).float()
    e = out[rows, b.actions] - y
    stats = {"q_mean": float(out.detach().mean()), "delta": -e.detach().double().numpy()}
    return huber(e), e.abs().detach(), stats


def dqn_loss(online, target, b: Batch, agent: AgentConfig, out: torch.Tensor) -> LossOut:
    """DQN: the target network's max at s'."""
    return _td_loss(online, target, b, agent, out, double=False)


def ddqn_loss(online, target, b: Batch, agent: AgentConfig, out: torch.Tensor) -> LossOut:
    """Double DQN: the online network's argmax at s', valued by the target network."""
    return _td_loss(online, target, b, agent, out, double=True)


LOSSES: dict[str, Callable[..., LossOut]] = {
    "adfq": adfq_loss,
    "dqn": dqn_loss,
    "ddqn": ddqn_loss,
}

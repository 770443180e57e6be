"""Q-attention TD learning as pure functions over a leading batch axis (docs/method.md sections 2 and 10).

One layer scores a translation Q-map (N, S, S, S) and K discrete heads packed in one vector (N, sum(bins)):
three 72-bin rotation axes and 2 gripper states for NBP, theta and relative-phi bins for NBV. As the released
`QAttentionAgent.update`: the double-DQN next value is the target net's Q at the online net's argmax, averaged over
the translation and the K heads; the target r + gamma (1 - terminal) v' is clamped at 0 (1-step as released; m-step
rows, `returns`, bootstrap with gamma^m); the TD error is the Huber loss of each chosen Q against that one target,
averaged over the 1 + K columns; an L1 penalty on every Q value is added; the loss is weighted by the PER importance
weights; the priority is sqrt(mean Huber delta), normalised by its batch maximum.
Not in the released code, each on the demo rows only and off (weight 0) unless a method or profile sets it: DQfD's
large-margin loss (`large_margin`, weight `margin_lambda`) and the cross-entropy of the Q-map and heads as logits
against the demo action (`cross_entropy`, weight `ce_lambda`; C2FARM-BC's and PerAct's supervised objective, the
whole loss of the BC baseline).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F

PRIORITY_EPS = 1e-10
"""Added under the square root of the priority (released code)."""


def split_heads(head_q: torch.Tensor, head_bins: Sequence[int]) -> list[torch.Tensor]:
    """Packed head Qs (N, sum(bins)) -> one (N, bins_k) tensor per head."""
    if head_q.shape[-1] != sum(head_bins):
        raise ValueError(f"head vector has {head_q.shape[-1]} entries, layout {tuple(head_bins)} "
                         f"needs {sum(head_bins)}")
    return list(torch.split(head_q, list(head_bins), dim=-1))


def argmax_voxel(q_map: torch.Tensor) -> torch.Tensor:
    """Voxel index (N, 3) long of the largest Q in each (N, S, S, S) map."""
    _, d, h, w = q_map.shape
    flat = q_map.reshape(q_map.shape[0], -1).argmax(-1)
    return torch.stack([flat // (h * w), (flat // w) % h, flat % w], dim=-1)


def flat_voxel(index: torch.Tensor, size: int) -> torch.Tensor:
    """Flat index (N,) into a (size, size, size) map of voxel index (N, 3): the inverse of `argmax_voxel`'s unravel."""
    return (index[:, 0] * size + index[:, 1]) * size + index[:, 2]


def argmax_heads(head_q: torch.Tensor, head_bins: Sequence[int]) -> torch.Tensor:
    """Greedy bin (N, K) long of each head."""
    heads = split_heads(head_q, head_bins)
    if not heads:
        return head_q.new_zeros(head_q.shape[0], 0, dtype=torch.long)
    return torch.stack([h.argmax(-1) for h in heads], dim=-1)


def gather_voxel(q_map: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Q (N,) of each map at voxel index (N, 3)."""
    return q_map[torch.arange(q_map.shape[0], device=q_map.device), index[:, 0], index[:, 1], index[:, 2]]


def gather_heads(head_q: torch.Tensor, bins: torch.Tensor, head_bins: Sequence[int]) -> torch.Tensor:
    """Q (N, K) of each head at bins (N, K)."""
    heads = split_heads(head_q, head_bins)
    if not heads:
        return head_q.new_zeros(head_q.shape[0], 0)
    return torch.cat([h.gather(1, bins[:, k : k + 1].long()) for k, h in enumerate(heads)], dim=-1)


def chosen_q(q_map: torch.Tensor, head_q: torch.Tensor, index: torch.Tensor, bins: torch.Tensor,
             head_bins: Sequence[int]) -> torch.Tensor:
    """Q (N, 1 + K) of a discrete action: translation first, then each head."""
    return torch.cat([gather_voxel(q_map, index)[:, None], gather_heads(head_q, bins, head_bins)], dim=-1)


def double_q_next_value(q_map_online: torch.Tensor, head_online: torch.Tensor, q_map_target: torch.Tensor,
                        head_target: torch.Tensor, head_bins: Sequence[int]) -> torch.Tensor:
    """Next-state value (N,): the target net's Qs at the online net's greedy action, averaged over 1 + K columns."""
    index, bins = argmax_voxel(q_map_online), argmax_heads(head_online, head_bins)
    return chosen_q(q_map_target, head_target, index, bins, head_bins).mean(-1)


def bellman_target(reward: torch.Tensor, terminal: torch.Tensor, next_value: torch.Tensor,
                   gamma: float, steps: torch.Tensor | int = 1) -> torch.Tensor:
    """m-step target (N,): R + gamma^m * (1 - terminal) * v', clamped at 0 as the released code.

    R is the discounted reward sum of the m (`steps`, per sample) transitions (`returns.n_step_rows`);
    m = 1 is the released 1-step target.
    """
    discount = gamma ** torch.as_tensor(steps, dtype=reward.dtype, device=reward.device)
    target = reward + discount * (1.0 - terminal.float()) * next_value
    return target.clamp(min=0.0)


def huber(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Elementwise Huber loss (smooth L1, threshold 1)."""
    return F.smooth_l1_loss(pred, target, reduction="none")


def td_errors(chosen: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Huber loss (N, 1 + K) of each chosen Q against the one per-sample target (N,)."""
    return huber(chosen, target[:, None].expand_as(chosen))


def l1_q_regulariser(q_map: torch.Tensor, head_q: torch.Tensor, l1_lambda: float) -> torch.Tensor:
    """Per-sample L1 penalty (N,): lambda * (mean |Q-map| + mean |head Q|); heads count 0 when there are none."""
    reg = q_map.abs().flatten(1).mean(-1)
    if head_q.shape[-1] > 0:
        reg = reg + head_q.abs().mean(-1)
    return l1_lambda * reg


def large_margin(q_map: torch.Tensor, head_q: torch.Tensor, index: torch.Tensor, bins: torch.Tensor,
                 head_bins: Sequence[int], margin: float) -> torch.Tensor:
    """DQfD's supervised large-margin loss (N,): max_a [Q(a) + margin * (a != a_E)] - Q(a_E), averaged over 1 + K
    columns."""
    columns = [(q_map.flatten(1), flat_voxel(index, q_map.shape[-1]))]
    columns += [(h, bins[:, k]) for k, h in enumerate(split_heads(head_q, head_bins))]
    best = torch.stack([(q + torch.full_like(q, margin).scatter(1, a[:, None], 0.0)).amax(-1) for q, a in columns], -1)
    return (best - chosen_q(q_map, head_q, index, bins, head_bins)).mean(-1)


def cross_entropy(q_map: torch.Tensor, head_q: torch.Tensor, index: torch.Tensor, bins: torch.Tensor,
                  head_bins: Sequence[int]) -> torch.Tensor:
    """Cross-entropy (N,) of the Q-map (as logits over all voxels) and of each head against a discrete action,
    averaged over the 1 + K terms."""
    terms = [F.cross_entropy(q_map.flatten(1), flat_voxel(index, q_map.shape[-1]), reduction="none")]
    terms += [F.cross_entropy(h, bins[:, k], reduction="none") for k, h in enumerate(split_heads(head_q, head_bins))]
    return torch.stack(terms, -1).mean(-1)


def qattention_loss(delta: torch.Tensor, qreg: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Scalar loss: mean over the batch of (mean TD delta + L1 penalty) * importance weight."""
    return ((delta + qreg) * weights).mean()


def td_priorities(delta: torch.Tensor) -> torch.Tensor:
    """Replay priorities (N,): sqrt(mean Huber delta + eps), divided by the batch maximum."""
    p = (delta.detach() + PRIORITY_EPS).sqrt()
    return p / p.max()

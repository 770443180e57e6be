"""n-step returns along chains (`agents.returns`), the m-step Bellman target, and that terminal rows
never evaluate their next states."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from ota_skill.agents import losses
from ota_skill.agents.qattention import TASK_REWARD, QAttentionConfig, QAttentionLayer
from ota_skill.agents.replay import PrioritizedReplayBuffer
from ota_skill.agents.returns import RETURN_STEPS, chain_ends, n_step_rows

# Two chains: rows 0-2 end terminal (a demo chain), rows 3-4 end in a timeout (a cut online episode).
REWARDS = torch.tensor([1.0, 2.0, 4.0, 8.0, 16.0])
TERMINAL = torch.tensor([False, False, True, False, False])
TIMEOUT = torch.tensor([False, False, False, False, True])
NEXT = torch.arange(5.0)[:, None] * 10  # next-state field: row t's is 10 t
SELF = torch.arange(5.0)[:, None]       # a field of the row itself


def rows():
    return {"reward": REWARDS.clone(), "next_x": NEXT.clone(), "x": SELF.clone()}


def test_chain_ends_and_an_unfinished_chain_is_refused():
    assert chain_ends(TERMINAL, TIMEOUT) == [3, 5]
    with pytest.raises(ValueError, match="ends no chain"):
        chain_ends(torch.tensor([True, False]), torch.tensor([False, False]))


def test_two_step_returns_by_hand():
    out, terminal, timeout = n_step_rows(rows(), TERMINAL, TIMEOUT, 2, 0.5, ["reward"], ["next_x"])
    assert out["reward"].tolist() == [1 + 0.5 * 2, 2 + 0.5 * 4, 4, 8 + 0.5 * 16, 16]
    assert out[RETURN_STEPS.name].tolist() == [2, 2, 1, 2, 1]
    assert out["next_x"][:, 0].tolist() == [10, 20, 20, 40, 40]  # row t + m - 1's next state
    assert out["x"][:, 0].tolist() == [0, 1, 2, 3, 4]
    assert terminal.tolist() == [False, True, True, False, False]
    assert timeout.tolist() == [False, False, False, True, True]


def test_one_step_is_the_identity_and_a_long_horizon_is_the_return_to_go():
    out, terminal, timeout = n_step_rows(rows(), TERMINAL, TIMEOUT, 1, 0.5, ["reward"], ["next_x"])
    assert torch.equal(out["reward"], REWARDS) and torch.equal(out["next_x"], NEXT)
    assert torch.equal(terminal, TERMINAL) and torch.equal(timeout, TIMEOUT)
    assert out[RETURN_STEPS.name].tolist() == [1] * 5
    out, terminal, _ = n_step_rows(rows(), TERMINAL, TIMEOUT, 10, 0.5, ["reward"], ["next_x"])
    assert out["reward"].tolist() == [1 + 1 + 1, 2 + 2, 4, 8 + 8, 16]
    assert terminal.tolist() == [True, True, True, False, False]


def test_m_step_bellman_target():
    target = losses.bellman_target(torch.tensor([0.5, 0.5, 0.5]), torch.tensor([0.0, 0.0, 1.0]),
                                   torch.tensor([1.0, 1.0, 1.0]), 0.9, torch.tensor([1, 3, 3]))
    assert torch.allclose(target, torch.tensor([0.5 + 0.9, 0.5 + 0.9 ** 3, 0.5]))


def test_terminal_rows_never_evaluate_their_next_states():
    layer = QAttentionLayer(QAttentionConfig(name="nbp", head_bins=(3, 2), head_names=("a", "b"), width=8, latent=4,
                                             dense_feats=16))
    specs = [TASK_REWARD, RETURN_STEPS, *layer.replay_elements()]
    gen = torch.Generator().manual_seed(0)
    n = 4
    batch = {e.name: (torch.randint(0, 2, (n, *e.shape), generator=gen) if np.issubdtype(e.dtype, np.integer)
                      else torch.rand(n, *e.shape, generator=gen)) for e in specs}
    batch[RETURN_STEPS.name] = torch.ones(n, dtype=torch.long)
    terminal = torch.tensor([True, False, True, False])
    batch["nbp_next_voxels"][terminal] = math.nan  # any use of a terminal row's next state would show
    buffer = PrioritizedReplayBuffer(specs, capacity=n, rng=np.random.default_rng(0))
    buffer.add(batch, terminal, torch.zeros(n, dtype=torch.bool))
    logs = layer.update(buffer.sample(n))
    assert all(math.isfinite(v) for v in logs.values())
    assert torch.isfinite(layer.last_priorities).all()

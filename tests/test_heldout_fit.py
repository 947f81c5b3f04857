"""experiments/heldout_fit.py: the held-out blocks are whole, every tenth, disjoint from the
fitted pool; agreement counts argmax hits."""

import importlib.util
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("heldout_fit", ROOT / "experiments/heldout_fit.py")
heldout_fit = importlib.util.module_from_spec(spec)
spec.loader.exec_module(heldout_fit)


def test_every_tenth_block_is_held_out_whole():
    held = heldout_fit.held_out(5000, block=200)
    # blocks 9 and 19 of 200 steps: 1800-1999 and 3800-3999
    expected = np.zeros(5000, dtype=bool)
    expected[1800:2000] = expected[3800:4000] = True
    np.testing.assert_array_equal(held, expected)
    assert heldout_fit.held_out(999, block=100).sum() == 99  # block 9 whole; block 19 absent


class _Fixed(torch.nn.Module):
    def __init__(self, q):
        super().__init__()
        self.q = torch.as_tensor(q, dtype=torch.float32)

    def forward(self, maps, feats):
        return self.q[feats[:, 0].long()]


def test_agreement_counts_the_argmax_hits():
    # state k's values are row k: argmax 2, 0, 1; labels 2, 1, 1 -> hits, miss, hit
    net = _Fixed([[0, 1, 5], [3, 1, 0], [0, 4, 1]])
    feats = torch.arange(3, dtype=torch.float32)[:, None]
    maps = torch.zeros(3, 1, 2, 2, dtype=torch.float16)
    labels = torch.tensor([2, 1, 1])
    got = heldout_fit.agreement(net, maps, feats, labels, np.array([0, 1, 2]), 3)
    np.testing.assert_array_equal(got, [True, False, True])

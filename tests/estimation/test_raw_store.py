"""The decoded copy of a log the choosing passes read back: the same bits, any rows, bounded reads."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.estimation.raw_store import RawBlock, RawStore


def _block(rng, lo: int, m: int, n: int = 3) -> RawBlock:
    t = (lo + np.arange(m)) * 1e-3
    return RawBlock(t, rng.standard_normal((m, n)), rng.standard_normal((m, n)), rng.standard_normal((m, n)),
                    ("a", "b", "c"))


def test_rows_read_back_are_the_appended_bits_across_block_edges():
    rng = np.random.default_rng(0)
    blocks = [_block(rng, 0, 700), _block(rng, 700, 0), _block(rng, 700, 301)]
    with RawStore(("a", "b", "c")).fill(blocks) as store:
        assert store.n_samples == 1001
        whole = {k: np.concatenate([getattr(b, k) for b in blocks]) for k in ("t", "q", "dq", "tau")}
        part = store.rows(650, 760)  # across the first block's end
        for key, value in whole.items():
            assert np.array_equal(getattr(part, key), value[650:760])  # bit for bit, not to rounding
        again = list(store.blocks(400))
        assert [b.n_samples for b in again] == [400, 400, 201]
        assert np.array_equal(np.concatenate([b.tau for b in again]), whole["tau"])
        clipped = store.rows(-5, 5000)  # clipped to the log
        assert clipped.n_samples == 1001 and clipped.names == ("a", "b", "c")


def test_a_block_of_the_wrong_shape_is_refused():
    with pytest.raises(InputError, match="RawBlock.q"):
        RawBlock(np.zeros(3), np.zeros((3, 2)), np.zeros((3, 3)), np.zeros((3, 3)), ("a", "b", "c"))

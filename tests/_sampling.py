"""The contract of ``sample_many``, shared by the tests of references and disturbances."""

from __future__ import annotations

import numpy as np


def assert_sample_many_draws_each_sample(sampler, n_copies: int) -> None:
    """A batch of copies drawn at once equals each copy drawn alone, bit for bit, and every
    copy's generator is left where drawing alone leaves it (the same number of draws)."""
    rngs = [np.random.default_rng(seed) for seed in range(n_copies)]
    batch = sampler.sample_many(rngs)
    assert batch.shape == (n_copies, sampler.n_params)
    for seed, (row, g) in enumerate(zip(batch, rngs, strict=True)):
        alone = np.random.default_rng(seed)
        np.testing.assert_array_equal(row, sampler.sample(alone))
        assert g.random() == alone.random()

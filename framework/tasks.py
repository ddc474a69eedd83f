"""Tasks drawn at random: start/goal pairs among a scene's reference views (``task.pairs``)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from framework.errors import ConfigError


def random_pair(ids: Sequence[str], pairs: int, pair: int, seed: int) -> tuple[str, str]:
    """Pair number ``pair`` of ``pairs`` (start, goal) pairs of distinct view ids, drawn from
    ``seed``.

    The pairs are drawn one after the other from one generator, so pair ``i`` is the same for
    any ``pairs > i``: a sweep over ``task.pair=range(20)`` extends one over ``range(10)``.
    The same pair can come up twice (draws are independent); start and goal never coincide.
    """
    if len(ids) < 2:
        raise ConfigError(f"task.pairs: the scene has {len(ids)} reference views; need two")
    if pairs < 1:
        raise ConfigError(f"task.pairs: {pairs}; allowed: 1 or more (0: task.start, task.goal)")
    if not 0 <= pair < pairs:
        raise ConfigError(f"task.pair: {pair} is not in 0..{pairs - 1} (task.pairs={pairs})")
    rng = np.random.default_rng(seed)
    draws = [rng.choice(len(ids), size=2, replace=False) for _ in range(pair + 1)]
    start, goal = draws[pair]
    return ids[int(start)], ids[int(goal)]

"""The team of threads of the step loop: its members join, or all call the team off; its
barrier lets none pass before all arrived."""

import numba
import numpy as np
import pytest

from demcal.engine import team
from demcal.engine.jit import njit


@njit(parallel=True)
def _relay(sync, seen, steps, size):
    """Each member writes the step it is at, passes a barrier, and checks that every member
    wrote the same step (``seen[8 + t]`` counts the torn views), twice per step."""
    joined = 0
    for t in numba.prange(size):
        if team.join(sync, size):
            joined += 1
            for s in range(steps):
                seen[t] = s
                team.barrier(sync, size)
                for u in range(size):
                    if seen[u] != s:
                        seen[8 + t] += 1
                team.barrier(sync, size)
    return joined


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
def test_two_threads_join_and_meet_at_every_barrier():
    numba.set_num_threads(2)
    sync, seen = np.zeros(team.SYNC_SIZE, np.int64), np.zeros(16, np.int64)
    assert _relay(sync, seen, 20_000, 2) == 2
    assert seen[:2].tolist() == [19_999, 19_999]
    assert seen[8:10].tolist() == [0, 0]


def test_members_run_one_after_another_call_the_team_off():
    """On one thread the first member waits in vain (``JOIN_TIMEOUT_CYCLES``) and calls the
    team off; the second, arriving later, sees it: none passes a barrier that would never
    open."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        sync, seen = np.zeros(team.SYNC_SIZE, np.int64), np.zeros(16, np.int64)
        assert _relay(sync, seen, 10, 2) == 0
        assert sync[team.JOIN] > team.CALLED_OFF
    finally:
        numba.set_num_threads(before)

"""Suite-wide pytest configuration."""

from __future__ import annotations

# The files that take longest (pytest --durations, 2026-12-21: the PR2 and
# cylinder closed loops on unseen objects 150 s, the sweeps 110 s, the apps
# 100 s, the PR2 flagship run 85 s, reliability 65 s, faults 45 s) go first.
# `make test` hands whole files to two processes in collection order
# (-n 2 --dist loadfile --no-loadscope-reorder; xdist's default order is by
# number of tests), so the long ones start at once and the short ones fill
# in behind them instead of one long file running alone at the end.
LONGEST_FIRST = (
    "test_robust_closed_loop.py",
    "test_sweep.py",
    "test_apps.py",
    "test_pr2_greedy_run.py",
    "test_reliability.py",
    "test_faults.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))

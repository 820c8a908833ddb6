"""eval.shards: --shard i/n parsing and a partition of the task list."""

import pytest

from mopor_maniskill.eval.shards import parse_shard, shard_items


def test_parse_shard_ok():
    assert parse_shard("0/1") == (0, 1)
    assert parse_shard("3/4") == (3, 4)
    assert parse_shard(" 1 / 2 ") == (1, 2)


@pytest.mark.parametrize("bad", ["3/2", "2/2", "a/b", "1", "1/2/3", "-1/2", "0/0", "", "/", "1/x"])
def test_parse_shard_errors(bad):
    with pytest.raises(ValueError, match="shard"):
        parse_shard(bad)


@pytest.mark.parametrize("n_items", [0, 1, 7, 24, 25])
@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
def test_shards_cover_everything_exactly_once(n_items, n):
    items = [("multi-10-po", 0, k, m) for k in range(n_items) for m in ("ours",)]
    parts = [shard_items(items, i, n) for i in range(n)]
    flat = [x for p in parts for x in p]
    assert sorted(flat) == sorted(items) and len(flat) == len(items)
    assert max(map(len, parts)) - min(map(len, parts)) <= 1
    assert parts == [shard_items(items, i, n) for i in range(n)]  # deterministic


def test_shard_items_rejects_bad_index():
    with pytest.raises(ValueError):
        shard_items([1, 2], 2, 2)

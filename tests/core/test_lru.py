"""core/lru.py: the per-process caches keep the most recent values and drop the oldest."""

from handeye_cli.core.lru import LRU


def test_the_least_recently_used_value_goes_first():
    cache: LRU[int] = LRU(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # "a" is now the most recent
    cache.put("c", 3)
    assert cache.get("b") is None and cache.get("a") == 1 and cache.get("c") == 3 and len(cache) == 2
    assert cache.pop("a") == 1 and cache.get("a") is None and len(cache) == 1

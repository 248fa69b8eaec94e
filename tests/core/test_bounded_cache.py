"""The bounded cache: built once per key, least recently used dropped first."""

from stack.core.bounded_cache import BoundedCache


def test_values_are_built_once_and_the_least_recently_used_goes_first():
    built: list[str] = []

    def build(key):
        return lambda: built.append(key) or key.upper()

    cache = BoundedCache(2)
    assert cache.get("a", build("a")) == "A" and cache.get("b", build("b")) == "B"
    assert cache.get("a", build("a")) == "A"  # a hit, and now the most recently used
    cache.get("c", build("c"))  # drops b, not a
    assert len(cache) == 2
    cache.get("a", build("a"))
    cache.get("b", build("b"))
    assert built == ["a", "b", "c", "b"]

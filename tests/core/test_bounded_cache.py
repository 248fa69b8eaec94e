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


def test_a_value_not_to_keep_is_returned_and_built_again_next_time():
    cache, built = BoundedCache(2), []
    build = lambda: built.append(1) or len(built)  # noqa: E731
    assert cache.get("k", build, keep=lambda v: False) == 1 and len(cache) == 0
    assert cache.get("k", build, keep=lambda v: v > 1) == 2 and len(cache) == 1
    assert cache.get("k", build) == 2 and built == [1, 1]  # kept from the second call on

"""planner.cache: one bounded build cache with a lock per key and one key policy."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import pytest

import robots
from planner import cache, nlp
from planner.cache import BuildCache
from planner.runtime import Runtime
from robots.base import LinkCapsule
from robots.pa10 import PA10


def test_the_least_recently_used_entry_is_evicted_at_the_bound():
    c = BuildCache("t", 2)
    c.get("a", lambda: 1)
    c.get("b", lambda: 2)
    assert c.get("a", lambda: -1) == (1, True)  # "a" now the most recently used
    c.get("c", lambda: 3)
    assert len(c) == 2 and "b" not in c and "a" in c and "c" in c
    assert c.builds == 3


def test_two_callers_of_one_new_key_build_it_once():
    c, started = BuildCache("t", 4), threading.Event()
    calls = []

    def build():
        calls.append(1)
        started.set()
        time.sleep(0.2)  # lets the second caller arrive during the build; passes either way
        return object()

    out = []
    first = threading.Thread(target=lambda: out.append(c.get("k", build)))
    first.start()
    started.wait()
    second = c.get("k", build)
    first.join()
    assert len(calls) == 1
    assert second[0] is out[0][0] and {second[1], out[0][1]} == {True, False}


def test_a_long_build_does_not_block_another_key():
    """The cache's own lock is never held during a build: another key is looked up and built
    while the first build is still under way (it ends only when told)."""
    c, started, release = BuildCache("t", 4), threading.Event(), threading.Event()

    def slow():
        started.set()
        release.wait(5.0)
        return "slow"

    t = threading.Thread(target=lambda: c.get("slow", slow))
    t.start()
    started.wait()
    assert c.get("fast", lambda: "fast") == ("fast", False)
    assert "slow" not in c  # still being built
    release.set()
    t.join()
    assert c.get("slow", lambda: "again") == ("slow", True)


def test_a_cache_of_no_entry_is_refused():
    with pytest.raises(ValueError, match="holds nothing"):
        BuildCache("t", 0)


def test_the_key_is_the_robot_model_not_the_instance():
    """Two instances of one model share their builds; another arm, or the same arm with other
    capsules, gets its own (a capsule's radius is a constant of the NLP)."""
    a, b = PA10(), PA10()
    assert a is not b and a.digest == b.digest
    assert cache.key(a, 6) == cache.key(b, 6) != cache.key(a, 7)
    assert robots.get("ur5").digest != a.digest != robots.get("panda").digest
    wider = PA10()
    wider.link_capsules = (replace(a.link_capsules[0], radius=0.07), *a.link_capsules[1:])
    assert isinstance(wider.link_capsules[0], LinkCapsule)
    assert wider.digest != a.digest


def test_an_nlp_built_for_one_instance_serves_another_of_the_same_model():
    rt = Runtime(processes=1)
    shape = nlp.Shape("pa10", 3, 0, samples_per_segment=2)
    first, hit1 = nlp.get(PA10(), shape, rt)
    again, hit2 = nlp.get(PA10(), shape, rt)
    assert (hit1, hit2) == (False, True) and again is first
    assert rt.nlps.builds == 1


def test_memo_builds_once_per_distinct_arguments():
    calls = []

    @cache.memo(2)
    def square(x):
        calls.append(x)
        return x * x

    assert [square(3), square(3), square(4)] == [9, 9, 16]
    assert calls == [3, 4] and len(square.cache) == 2


def test_a_byte_budget_evicts_the_oldest_until_the_rest_fits():
    c = BuildCache("t", 10, budget=100.0, weigh=lambda v: v)
    for k, w in (("a", 40.0), ("b", 40.0), ("c", 40.0)):
        c.get(k, lambda w=w: w)
    assert "a" not in c and "b" in c and "c" in c and c.weight == 80.0 and c.evictions == 1
    c.get("big", lambda: 500.0)  # the newest is kept, however large
    assert len(c) == 1 and "big" in c and c.weight == 500.0


def test_a_budget_needs_a_weight():
    with pytest.raises(ValueError, match="budget"):
        BuildCache("t", 2, budget=1.0)


def test_an_nlp_estimates_its_memory_from_its_instructions():
    """The weight the byte budget counts: positive and larger for a larger NLP (the bench
    compares it with the resident memory a build adds)."""
    rt = Runtime(processes=1)
    small, _ = nlp.get(PA10(), nlp.Shape("pa10", 3, 0, samples_per_segment=2), rt)
    large, _ = nlp.get(PA10(), nlp.Shape("pa10", 3, 1, samples_per_segment=2), rt)
    assert 0 < small.memory_estimate < large.memory_estimate
    assert rt.nlps.weight == pytest.approx(small.memory_estimate + large.memory_estimate)


def test_an_eviction_gives_the_memory_back():
    """on_evict (the runtime's: glibc's malloc_trim) runs after values were evicted, not on a
    hit or a build that evicts nothing."""
    trims = []
    c = BuildCache("t", 1, on_evict=lambda: trims.append(len(c)))
    c.get("a", lambda: 1)
    c.get("a", lambda: 1)
    assert trims == []
    c.get("b", lambda: 2)
    assert trims == [1] and "a" not in c


def test_evict_oldest_takes_the_least_recently_used_and_gives_the_memory_back():
    trims = []
    c = BuildCache("t", 4, on_evict=lambda: trims.append(len(c)))
    for k in "abc":
        c.get(k, lambda k=k: k)
    c.get("a", lambda: "a")  # a hit: "b" is now the least recently used
    assert c.evict_oldest() and "b" not in c and len(c) == 2 and trims == [2]
    assert c.evict_oldest() and c.evict_oldest() and not c.evict_oldest()
    assert c.evictions == 3 and len(c) == 0

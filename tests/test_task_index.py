"""The task index keeps its names sorted through every write, and answers ``involving`` in that
order whether few tasks or most of them involve the class."""

from __future__ import annotations

import random

from semrob.tasks.index import Entry, TaskIndex


def _entry(rng: random.Random, values: list[str]) -> Entry:
    return Entry(1, 1, None, frozenset(rng.sample(values, rng.randint(0, 3))))


def test_names_stay_sorted_and_involving_agrees_with_a_brute_force_answer():
    rng = random.Random(7)
    values = ["common"] * 6 + [f"rare{i}" for i in range(40)]  # "common": most tasks
    index = TaskIndex({f"T{rng.randrange(10_000)}": _entry(rng, values) for _ in range(400)})
    for step in range(3_000):
        if step % 50 == 0:  # read in between, so the sorted names exist while writes come
            assert index.names() == sorted(index.entries)
        name = f"T{rng.randrange(10_000)}"
        if name in index.entries and rng.random() < 0.5:
            index._put(name, None)  # the task goes
        else:
            index._put(name, _entry(rng, values))  # a new task, or a new version of one
    assert index.names() == sorted(index.entries)
    for asked in (["common"], ["rare1"], ["rare1", "rare2", "nowhere"], [], ["common", "rare3"]):
        want = sorted(n for n, e in index.entries.items() if e.involves & set(asked))
        assert index.involving(asked) == want, asked
    assert len(index.involving(["common"])) * 8 > len(index.entries)  # the pass over names
    assert 0 < len(index.involving(["rare1"])) * 8 < len(index.entries)  # the sort

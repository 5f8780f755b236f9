import topics.timing as timing
from topics.timing import interleaved_times


def test_variants_take_turns_after_their_warm_up(monkeypatch):
    monkeypatch.setattr(timing, "SETTLE_SECONDS", 0.0)
    order = []
    calls = {name: (lambda n=name: order.append(n)) for name in ("a", "b")}
    times = interleaved_times(calls, rounds=3, runs=2, warmup=1)
    assert {name: len(values) for name, values in times.items()} == {"a": 3, "b": 3}
    assert order == ["a", "b"] + ["a", "a", "b", "b"] * 3
    assert all(value >= 0 for values in times.values() for value in values)

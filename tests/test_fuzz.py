"""Every input parser on damaged real files: accepted, or refused with one line; never a
traceback nor a NaN let through (a short run of `traffic3d bench fuzz`)."""

from traffic3d.core.bench.fuzz import bench_fuzz, mutate


def test_every_parser_refuses_damage_with_one_line(shared, tmp_path):
    report = bench_fuzz(shared, tmp_path, cases=60, seed=7)
    assert report["failures"] == 0, report["failure_cases"]
    assert len(report["parsers"]) >= 16
    for name, counts in report["parsers"].items():
        assert counts["accepted"] + counts["rejected_one_line"] == 60, name
        assert counts["rejected_one_line"] > 0, f"{name}: no damage was ever refused"


def test_mutations_are_reproducible_and_damage_the_input():
    import numpy as np

    seed = b"- { geom: {id1: 5, id0: 1, ts0: 1511, g0: 682 425 713 511 } }\n" * 3
    first = [mutate(seed, np.random.default_rng(3)) for _ in range(1)]
    again = [mutate(seed, np.random.default_rng(3)) for _ in range(1)]
    assert first == again
    changed = sum(mutate(seed, np.random.default_rng(k)) != seed for k in range(50))
    assert changed >= 45

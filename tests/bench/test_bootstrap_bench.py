"""bench.aggregate: rliable's statistics and the fast ones, timed side by side, give the same
bootstrap numbers."""

from bench.aggregate import bench_aggregate, print_aggregate


def test_the_aggregate_benchmark_times_both_and_finds_the_same_numbers(capsys):
    r = bench_aggregate(repeats=1, reps=50)
    assert r["equal"] == {"profile": True, "iqm_mean": True}
    assert set(r["median_s"]) == {
        "profile_rliable",
        "profile_fast",
        "iqm_mean_rliable",
        "iqm_mean_fast",
    }
    assert all(v > 0 for v in r["median_s"].values())
    print_aggregate(r)
    assert "same numbers: True" in capsys.readouterr().out

"""The benchmarks' own arithmetic (their figures go to docs/results.md)."""

from __future__ import annotations

from benchmarks.methods import oracle


def test_oracle_takes_each_photos_least_error_over_photos_every_method_answered():
    hybrid = {"a": 0.5, "b": 7.0, "c": 2.0}
    network = {"a": 1.5, "b": 1.0, "d": 0.1}  # "d": the hybrid did not answer it
    assert oracle([hybrid, network]) == [0.5, 1.0]
    assert oracle([hybrid]) == [0.5, 7.0, 2.0]  # by id


def test_weak_ids_reads_the_flag_column(tmp_path):
    from benchmarks.methods import weak_ids

    path = tmp_path / "predictions.csv"
    path.write_text("id,pitch_deg,weak\na,1.0,0\nb,2.0,1\nc,3.0,1\n")
    assert weak_ids(path) == {"b", "c"}

"""The benchmark harness runs (timings are benchmarks, not tests: only the smallest size, few steps)."""

from __future__ import annotations

import json

from scenarios.cli import main


def test_bench_writes_its_report(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--device", "cpu", "--sizes", "5000", "--steps", "2", "--warmup", "1", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    (result,) = report["results"]
    assert report["device"] == "cpu" and result["steps"] == 2
    assert 2000 < result["particle_count"] < 20000
    assert result["particle_steps_per_s"] > 0 and result["melt_particles"] > 0
    assert "particle-steps/s" in capsys.readouterr().out


def test_bench_rejects_bad_sizes(capsys):
    assert main(["bench", "--device", "cpu", "--sizes", "ten"]) == 2
    assert "--sizes" in capsys.readouterr().err

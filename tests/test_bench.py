"""The benchmark script runs and reports its figures (smoke test: no timing is asserted)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_quick_json_reports_every_figure() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "bench.py"), "--quick", "--json"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads(r.stdout)  # exactly one JSON object
    assert isinstance(data["fxpmath_ratio"], float | int) and data["fxpmath_ratio"] > 0
    assert data["batch_steps_per_s"] and all(v > 0 for v in data["batch_steps_per_s"].values())
    assert data["closed_loop_fixed_over_float"] > 0
    # --quick sizes are not the full-size ones the targets are stated for: nothing is "met"
    assert data["targets"] and all(t["met"] is None for t in data["targets"].values())

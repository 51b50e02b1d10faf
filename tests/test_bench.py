"""The benchmark script runs and reports its figures (smoke test: no timing is asserted)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from .conftest import need_tool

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
    # the exploration and generated-code figures
    assert data["sweep_s"] > 0 and data["sweep_smallest_wl"] is not None
    assert data["optimize_s"] > 0 and data["optimize_designs_simulated"] > 0
    assert data["c_step_ns"] is not None and data["c_step_ns"] > 0
    for key in ("verilog_verilator", "verilog_icarus", "vhdl_ghdl"):
        assert data["simulators"][key]["passed"] and data["simulators"][key]["steps_per_s"] > 0
    assert {"sweep_21wl_x_3sc_s <= 5 (sweep command path)", "optimize_s <= 120 (default config)",
            "c_step_ns <= 100 (gcc -O2)"} <= set(data["targets"])
    # the compiled kernels beside the interpreter (section 7) and the wide path
    assert data["compiled_step_ns"] > 0 and data["closed_loop_step_ns"] > 0
    assert set(data["kernel_step_ns"]) == {"table", "design"}  # --quick: no graph kernel
    assert all(v > 0 for v in data["kernel_first_call_s"].values())
    assert data["wide_steps_per_s"] > 0 and data["pure_vm_wl40_steps_per_s"] > 0
    assert data["wide_kernel_first_call_s"] > 0 and data["compiled_over_c_step"] > 0
    assert data["profile_open_loop_empty_step_ns"] > 0
    assert data["profile_closed_loop_empty_step_ns"] > 0
    assert data["hand_step_ns"] > 0 and data["hand_step_equals_float_reference"] is True
    assert "first_run_s" not in data  # section 8 (cold compiles, minutes) is not --quick's


def test_the_hand_written_step_equals_the_float_reference_and_the_check_can_fail() -> None:
    """bench/hand_step.c (the benchmark's hand-written anchor) gives the float reference's
    DAC codes on the soft scenario's ADC codes; given k_p 0.1 % off, the same check fails."""
    sys.path.insert(0, str(ROOT / "bench"))
    from bench import bench_hand_step
    from fxp_bilateral.pipeline import Pipeline

    need_tool("gcc")
    pipe = Pipeline()
    codes = pipe.float_runs([pipe.cfg.params.scenario("soft")])[0].codes
    assert codes is not None
    assert bench_hand_step(pipe, codes, 1)["hand_step_equals_float_reference"] is True
    off = bench_hand_step(pipe, codes, 1, scale={"k_p": 1.001})
    assert off["hand_step_equals_float_reference"] is False

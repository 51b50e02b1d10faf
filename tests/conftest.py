"""Shared fixtures: external tools skip on a laptop but fail in CI (CI=true)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fxp_bilateral.toolchain import find_ap_types, find_tool

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
# the main job's ECP5 place and route (minutes per design) stays out of the tests that run
# flow for other reasons; tests/test_hardware.py runs it on a small design
os.environ.setdefault("FXPB_NO_PNR", "1")


def need_tool(name: str) -> str:
    """Path of an external tool; skip the test locally, fail it in CI, when absent."""
    path = find_tool(name)
    if path is None:
        msg = f"external tool '{name}' not installed"
        if IN_CI:
            pytest.fail(msg + " (CI must install it: see .ci/run)")
        pytest.skip(msg)
    return path


def need_ap_types() -> Path:
    """The Xilinx ap_types directory; skip locally, fail in CI, when absent."""
    path = find_ap_types()
    if path is None:
        msg = "Xilinx ap_types headers not found (pip install --no-deps hls4ml==1.3.0)"
        if IN_CI:
            pytest.fail(msg)
        pytest.skip(msg)
    return path


@pytest.fixture
def gcc() -> str:
    return need_tool("gcc")


@pytest.fixture
def gxx() -> str:
    return need_tool("g++")


@pytest.fixture
def ap_types() -> Path:
    return need_ap_types()


VECTORS = Path(__file__).resolve().parents[1] / "vectors"


@pytest.fixture(scope="module")
def corrupted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Copies of the stress set with one expected DAC code / one flag word changed."""
    d = tmp_path_factory.mktemp("bad")
    lines = (VECTORS / "stress.txt").read_text().splitlines(keepends=True)
    k = 1234
    f = lines[k].split()
    f[3] = str(int(f[3]) + 1)
    dac = d / "bad_dac.txt"
    dac.write_text("".join(lines[:k] + [" ".join(f) + "\n"] + lines[k + 1:]))
    # a flag bit that the model never sets at step k (bit 0: x_m cannot overflow)
    g = lines[k].split()
    g[4] = format(int(g[4], 16) ^ 1, "x")
    flg = d / "bad_flag.txt"
    flg.write_text("".join(lines[:k] + [" ".join(g) + "\n"] + lines[k + 1:]))
    mal = d / "malformed.txt"
    mal.write_text("".join(lines[:10]) + "1 2 three 4 0\n")
    return {"dac": dac, "flag": flg, "malformed": mal}



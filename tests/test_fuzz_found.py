"""What an independent random-graph fuzzer found the tool getting wrong, each reproduced
exactly as it was reported, through the installed command's code path.

1. A square (``mul(a, a)``) on the compiled double-word design kernel gave wrong golden
   vectors (stress line 1: ``y0 = 32767`` with flags 6 where the semantics give 2), and on
   the default kernel choice only once ``design`` had compiled that kernel: numba marks
   signed int64 arithmetic ``nsw`` (no signed wrap) for LLVM, and the kernel's 32-bit limb
   products wrap (engines/wide.py now computes its words unsigned).
2. A constant of −1e21 compared with an input crashed the double-word kernel (numba folding
   ``((-111022)) << 53`` into an integer beyond int64): constants are aligned in Python now.
3. The same module's C failed ``-Werror=type-limits`` (an int64 operand compared in place
   with a constant beyond its range): comparisons are spelled through locals now.
4. A constant typed ``<±18,62>`` (IWL − WL > 32) aborted the HLS testbench in ap_fixed
   (``T v = 0`` converts through ``ap_fixed<32,32>``).
5. A primed register nothing reads left Verilog's ``primed`` bit unread: Verilator ``-Wall``
   failed (UNUSEDSIGNAL). The netlist drops the priming of a register nothing reads.

Each module runs on every kernel kind (``FXPB_KERNEL`` table, graph, design; the square also
on ``auto`` with a cold kernel cache and after ``design`` compiled its kernel, as reported) —
identical vector bytes, held against an oracle written here or the node-by-node reference —
and then through every target (C with the sanitizers,
HLS C++, Verilog on Verilator and Icarus, VHDL on GHDL), every step of every set.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from fxp_bilateral.cli.main import cli
from fxp_bilateral.engines import kernel as kmod
from fxp_bilateral.engines import sim
from fxp_bilateral.engines.reference import fixed_run
from fxp_bilateral.load import load_config
from fxp_bilateral.pipeline import Pipeline

from .conftest import need_ap_types, need_tool

HEAD = '''from fxp_bilateral.controllers import Graph, GraphBuilder, Op, Params


def build(p: Params) -> Graph:
    b = GraphBuilder()
    b.input("u0", p.sensors.adc_bits)
    b.input("u1", p.sensors.adc_bits)
'''
TAIL = '''    b.output("y1", "sub", "u0", "u1", bits=p.sensors.dac_bits)
    return b.build(["y0", "y1"])
'''
SCENARIO = '[scenarios.fz]\ntrajectory = [[0.002, "hold"], [0.004, 0.003]]\n'

#: name -> (the body of build() between the inputs and y1, the config's [types] lines)
CASES: dict[str, tuple[str, str]] = {
    "square": ('''    b.op("a", "add", "u0", "u1")
    b.op("sq", "mul", "a", "a")
    b.output("y0", "add", "sq", "u1", bits=p.sensors.dac_bits)
''', '[types.nodes]\na = "<±38,18>"\nsq = { type = "<±30,30>", round = "truncate" }\n'),
    # the 8-bit design of the report (a select of a square), its sum typed wide as the
    # fuzzer typed it: the square's exact product passes 64 bits
    "square8": ('''    b.op("n13", "add", "u0", "u1")
    b.op("n14", "mul", "n13", "n13")
    b.op("c", "gt", "u0", "u1")
    b.op("n15", "select", "c", "n14", "u1")
    b.output("y0", "add", "n15", "u1", bits=p.sensors.dac_bits)
''', '[types.default]\nwl = 8\n[types.nodes]\nn13 = "<±34,18>"\n'),
    "huge_compare": ('''    b.const("k1", -1e21)
    b.op("b1", "gt", "u0", "k1")
    b.op("n1", "select", "b1", "u0", "u1")
    b.output("y0", "add", "n1", "u1", bits=p.sensors.dac_bits)
''', ""),
    "iwl_beyond_wl": ('''    b.const("k1", 2.0 ** 60)
    b.op("n1", "mul", "k1", "u0")
    b.op("b1", "gt", "n1", "u1")
    b.op("n2", "select", "b1", "u0", "u1")
    b.output("y0", "add", "n2", "u1", bits=p.sensors.dac_bits)
''', '[types.nodes]\nk1 = "<±18,62>"\n'),
    "primed_unread": ('''    b.op("d", "sub", "u0", "u1")
    b.delay("r1", "d", prime=True)
    b.output("y0", "add", "d", "u1", bits=p.sensors.dac_bits)
''', ""),
    # the documented ends of the constant range, both included (2^-100 was refused as
    # quantizing to 0, 2^100 as outside the range)
    "constant_ends": ('''    b.const("tiny", 2.0 ** -100)
    b.const("huge", -(2.0 ** 100))
    b.op("n1", "mul", "tiny", "u0")
    b.op("b1", "lt", "huge", "u1")
    b.op("n2", "select", "b1", "n1", "u1")
    b.output("y0", "add", "n2", "u1", bits=p.sensors.dac_bits)
''', ""),
}
#: y1 of the report (the neg of d) in the primed-register case
Y1 = {"primed_unread": '    b.output("y1", "neg", "d", bits=p.sensors.dac_bits)\n'}
KINDS = ("table", "graph", "design")


def module(tmp: Path, case: str) -> Path:
    """The reported module and its config in ``tmp``; the config's path."""
    body, types = CASES[case]
    tail = TAIL if case not in Y1 else Y1[case] + TAIL.split("\n", 1)[1]
    (tmp / f"{case}.py").write_text(HEAD + body + tail)
    cfg = tmp / f"{case}.toml"
    cfg.write_text(f'[controller]\nname = "{case}.py:build"\n{types}{SCENARIO}')
    return cfg


def run(*args: str) -> str:
    r = CliRunner().invoke(cli, list(args))
    assert r.exit_code == 0, r.stderr
    return r.stdout


def folder_bytes(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def square_oracle(codes: np.ndarray) -> tuple[list[tuple[int, int]], list[int]]:
    """The report's square module by hand: a = u0 + u1 exactly (<±38,18> holds it), sq = a²
    saturated to <±30,30> (integers: truncating drops nothing), y0 = sq + u1 and y1 = u0 − u1
    saturated to 16 bits; the sticky flags of a, sq, y0, y1 (bits 0–3)."""
    out, flags, sticky = [], [], 0
    for u0, u1 in codes.tolist():
        a = u0 + u1
        sq = a * a
        if sq > 2**29 - 1:
            sq, sticky = 2**29 - 1, sticky | 2
        y0, y1 = sq + u1, u0 - u1
        for bit, y in ((4, y0), (8, y1)):
            if not -(2**15) <= y < 2**15:
                sticky |= bit
        out.append((min(max(y0, -(2**15)), 2**15 - 1), min(max(y1, -(2**15)), 2**15 - 1)))
        flags.append(sticky)
    return out, flags


def read_set(d: Path, name: str) -> tuple[np.ndarray, list[tuple[int, int]], list[int]]:
    rows = [ln.split() for ln in (d / f"{name}.txt").read_text().splitlines()]
    codes = np.array([[int(r[0]), int(r[1])] for r in rows], dtype=np.int64)
    return codes, [(int(r[2]), int(r[3])) for r in rows], [int(r[4], 16) for r in rows]


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_reported_designs_on_every_kernel_and_every_target(
        case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for t in ("gcc", "g++", "verilator", "iverilog", "ghdl"):
        need_tool(t)
    need_ap_types()
    cfg = module(tmp_path, case)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # a cold kernel cache
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    got: dict[str, dict[str, bytes]] = {}
    if case == "square":  # as reported: right on a cold cache, wrong once `design` compiled
        pipe = Pipeline(load_config(cfg))
        src = kmod._wide_source(sim._program(pipe.graph), pipe.netlist)
        assert not kmod.cached(src)  # (first: no kernel of it loaded yet)
        monkeypatch.setenv("FXPB_KERNEL", "auto")
        run("vectors", "--config", str(cfg), "--scenario", "fz", "--out",
            str(tmp_path / "cold"))
        got["auto, cold cache"] = folder_bytes(tmp_path / "cold")
        run("design", "--config", str(cfg))  # every scenario: pays the double-word kernel
        assert kmod.cached(src)
        run("vectors", "--config", str(cfg), "--scenario", "fz", "--out",
            str(tmp_path / "warm"))
        got["auto, after design"] = folder_bytes(tmp_path / "warm")
    for kind in KINDS:
        monkeypatch.setenv("FXPB_KERNEL", kind)
        out = tmp_path / f"v-{kind}"
        run("vectors", "--config", str(cfg), "--scenario", "fz", "--out", str(out))
        got[kind] = folder_bytes(out)
    first = got["table"]
    for how, files in got.items():
        assert files == first, f"{case}: the vectors on {how} differ from the interpreter's"
    d = tmp_path / "v-table"
    assert json.loads(first["meta.json"])["sets"]["stress"]["steps"] == 20_000
    design = Pipeline(load_config(cfg)).design
    for name in ("fz", "stress"):
        codes, dac, flags = read_set(d, name)
        if case == "square":
            want, want_flags = square_oracle(codes)
            assert (dac, flags) == (want, want_flags)
            if name == "stress":
                assert (dac[0], flags[0]) == ((2, 2), 0)  # line 1: codes 0, −2
        else:
            n = len(codes) if name == "fz" else 3000  # the reference: ~5 k steps/s
            ref, _ = fixed_run(design, [tuple(c) for c in codes[:n].tolist()])
            assert dac[:n] == ref
    r = CliRunner().invoke(cli, ["verify", "all", "--config", str(cfg), "--vectors", str(d),
                                 "--sanitize", "--full", "--json"])
    assert r.exit_code == 0, r.stdout + r.stderr
    res = json.loads(r.stdout)
    assert res["passed"] and {(x["target"], x["tool"]) for x in res["results"]} == {
        ("c", "gcc"), ("c", "gcc-sanitize"), ("hls", "g++"), ("verilog", "verilator"),
        ("verilog", "icarus"), ("vhdl", "ghdl")}
    assert all(x["steps"] == x["set_steps"] for x in res["results"])


def test_a_primed_register_closing_a_loop_is_refused_naming_it(tmp_path: Path) -> None:
    """Was: "cycle without a register: r -> m -> s -> r" — though r is a register."""
    (tmp_path / "loop.py").write_text(HEAD + '''    b.const("c", 0.5)
    b.delay("r", "s", prime=True)
    b.op("m", "mul", "r", "c")
    b.op("s", "add", "m", "u0")
    b.output("y0", "add", "s", "u1", bits=p.sensors.dac_bits)
''' + TAIL)
    r = CliRunner().invoke(cli, ["design", "--controller", str(tmp_path / "loop.py")])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "the primed register r closes the loop r -> m -> s -> r" in r.stderr
    assert "cycle without a register" not in r.stderr


def test_a_generated_target_that_does_not_build_is_a_failure_of_the_tool(
        tmp_path: Path) -> None:
    """Was: exit 2 (bad input). A build failure is a failing row for that testbench, the
    other targets still run, exit 1."""
    for t in ("gcc", "g++", "verilator", "iverilog", "ghdl"):
        need_tool(t)
    need_ap_types()
    cfg = module(tmp_path, "primed_unread")
    run("vectors", "--config", str(cfg), "--scenario", "fz", "--out", str(tmp_path / "v"))
    run("generate", "all", "--config", str(cfg), "--out", str(tmp_path / "g"))
    c = tmp_path / "g" / "c" / "fxpb_controller.c"
    text = c.read_text()
    assert "    (void)sat;\n" in text
    c.write_text(text.replace("    (void)sat;\n", "    (void)sat;\n    int64_t unused;\n", 1))
    r = CliRunner().invoke(cli, ["verify", "all", "--config", str(cfg), "--vectors",
                                 str(tmp_path / "v"), "--code", str(tmp_path / "g"), "--json"])
    assert r.exit_code == 1, r.stderr
    res = json.loads(r.stdout)["results"]
    c_rows = [x for x in res if x["target"] == "c"]
    assert c_rows and not any(x["passed"] for x in c_rows)
    assert all("build failed (gcc)" in x["message"] and "unused" in x["message"]
               for x in c_rows)
    assert all(x["passed"] for x in res if x["target"] != "c")


# --- the check every vector folder passes before it is written (targets/vector_check.py) ---

def test_the_vector_check_refuses_a_wrong_code_or_flag_naming_set_and_step() -> None:
    """A DAC code one off, in a closed-loop set or the stress set, or a flag set a step late:
    refused (ToolFailure) by the table interpreter; one off in an exact design's stress set
    (no compiled interpreter): by the node-by-node reference."""
    import dataclasses

    from fxp_bilateral.errors import ToolFailure
    from fxp_bilateral.targets.vector_check import check_sets
    from fxp_bilateral.targets.vectors import sets_from_runs

    from .helpers import WIDE, open_loop_set, stress_codes

    pipe = Pipeline(load_config(None))
    sc = pipe.cfg.params.scenario("soft")
    short = dataclasses.replace(sc, trajectory=((0.02, None), (0.04, 0.003)))
    sets = sets_from_runs(pipe.cfg, pipe.design, pipe.fixed_runs([short]))
    check_sets(pipe.design, sets)  # as the engine wrote them: accepted

    def planted(k: int, j: int) -> list:
        dac = sets[k].dac.copy()
        dac[1234, j] += 1
        return [*sets[:k], dataclasses.replace(sets[k], dac=dac), *sets[k + 1:]]

    with pytest.raises(ToolFailure, match=r"vector set soft, step 1234: the engine gives "
                       r"dac_s = .*, the table interpreter .*; the vectors are not written"):
        check_sets(pipe.design, planted(0, 1))
    with pytest.raises(ToolFailure, match=r"vector set stress, step 1234: .* dac_m"):
        check_sets(pipe.design, planted(1, 0))
    stress = sets[1]
    node = next(j for j, k in enumerate(stress.first_overflow) if k >= 0)
    first = stress.first_overflow.copy()
    first[node] += 1
    with pytest.raises(ToolFailure, match=r"vector set stress: the engine's overflow flag of "
                       rf"{pipe.design.graph.quantized[node].name} \(first step "):
        check_sets(pipe.design, [dataclasses.replace(stress, first_overflow=first)])
    wide = Pipeline(dataclasses.replace(load_config(None), types=WIDE, source="wide"))
    assert not wide.netlist.fits_int64
    vs = open_loop_set(wide, "stress", stress_codes(300, seed=3))
    check_sets(wide.design, [vs])
    dac = vs.dac.copy()
    dac[5, 0] += 1
    with pytest.raises(ToolFailure, match=r"step 5: .* the node-by-node reference"):
        check_sets(wide.design, [dataclasses.replace(vs, dac=dac)])


def test_vectors_from_a_planted_engine_defect_are_not_written(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The double-word kernel's cells one LSB off (a planted rounding defect): `vectors` on
    it exits 1 naming the first wrong step, and writes nothing."""
    from fxp_bilateral.engines.kernel import _Wide

    cfg = module(tmp_path, "square")
    true_quantize = _Wide.quantize_wide

    def planted(self: _Wide, r: np.ndarray, j: int) -> list[str]:
        return [*true_quantize(self, r, j), "tl = tl + _U(1)"]

    monkeypatch.setattr(_Wide, "quantize_wide", planted)
    monkeypatch.setattr(kmod, "_wide_src", {})  # not the true source memoised earlier
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("FXPB_KERNEL", "design")
    r = CliRunner().invoke(cli, ["vectors", "--config", str(cfg), "--scenario", "fz", "--out",
                                 str(tmp_path / "v")])
    assert r.exit_code == 1 and r.stderr.count("\n") == 1, r.stderr
    assert "the table interpreter" in r.stderr or "node-by-node reference" in r.stderr
    assert "the vectors are not written" in r.stderr
    assert not (tmp_path / "v").exists()

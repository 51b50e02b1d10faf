"""The package's structure: no import cycles, no quantization rule outside the netlist, one
HDL statement model, no citation of the internal specification. Each checker is shown failing
once on a planted defect."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "fxp_bilateral"


# --- import cycles ---------------------------------------------------------------------------
def module_imports(pkg_dir: Path) -> dict[str, set[str]]:
    """Module → the package's modules it imports, counting every import statement (module
    level, inside functions and under TYPE_CHECKING); importing a submodule imports its
    package's ``__init__`` too."""
    top = pkg_dir.name
    files = {}
    for f in pkg_dir.rglob("*.py"):
        parts = f.relative_to(pkg_dir.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        files[name] = f
    graph: dict[str, set[str]] = {m: set() for m in files}
    for m, f in files.items():
        here = m.split(".") if f.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[: len(here) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                parts = t.split(".")
                for k in range(1, len(parts) + 1):  # the packages on the way are imported too
                    cand = ".".join(parts[:k])
                    if cand in files and cand != m and cand.startswith(top):
                        graph[m].add(cand)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), as import cycles.
    A package's own ``__init__`` reached from its submodules is not a cycle by itself (Python
    runs the package first); an edge from the ``__init__`` back to a submodule that imports
    the package is."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def edges(v: str) -> set[str]:
        # a submodule's edge to its own package's __init__ is the import machinery's
        return {w for w in graph[v] if not v.startswith(w + ".")}

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_package_has_no_import_cycles() -> None:
    assert cycles(module_imports(PKG)) == []


def test_the_cycle_check_finds_a_planted_cycle(tmp_path: Path) -> None:
    pkg = tmp_path / "fxp_bilateral"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .sub import b  # hidden in a function\n")
    (pkg / "sub" / "b.py").write_text("from typing import TYPE_CHECKING\n"
                                      "if TYPE_CHECKING:\n    from .. import a\n")
    (pkg / "c.py").write_text("from .sub import b\n")
    assert cycles(module_imports(pkg)) == [["fxp_bilateral.a", "fxp_bilateral.sub.b"]]


def package_imports(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph seen by package: every module stands for its top-level package under
    fxp_bilateral (a top-level module for itself); the root ``__init__`` is left out."""
    def pkg(m: str) -> str:
        return ".".join(m.split(".")[:2])

    out: dict[str, set[str]] = {}
    for m, ts in graph.items():
        if m.count(".") == 0:
            continue
        out.setdefault(pkg(m), set()).update(
            pkg(t) for t in ts if t.count(".") and pkg(t) != pkg(m))
    return out


def test_no_package_imports_another_that_imports_it_back() -> None:
    """Packages form layers: model, fixedpoint, netlist, engines, targets, … up to the
    pipeline, the stages and the CLI (every import statement counted, as for modules)."""
    assert cycles(package_imports(module_imports(PKG))) == []


def test_the_package_check_finds_a_planted_package_cycle(tmp_path: Path) -> None:
    pkg = tmp_path / "fxp_bilateral"
    for sub in ("low", "high"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "high" / "a.py").write_text("from ..low import b\n")
    (pkg / "low" / "b.py").write_text("")
    assert cycles(package_imports(module_imports(pkg))) == []
    (pkg / "low" / "c.py").write_text("def f():\n    from ..high import a  # upward\n")
    assert cycles(module_imports(pkg)) == []  # no module cycle …
    assert cycles(package_imports(module_imports(pkg))) == [
        ["fxp_bilateral.high", "fxp_bilateral.low"]]  # … but the packages import each other


#: the packages and top-level modules of fxp_bilateral in layers, lowest first: a package
#: imports only from its own layer (without a cycle) or below. The analysis, the exploration
#: and the comparison read a run through :class:`fxp_bilateral.run.Run` and sit below the
#: targets, the loader and the pipeline; the controllers declare their design rules with
#: fixedpoint's tables and sit below the netlist's users.
LAYERS: list[set[str]] = [
    {"errors", "params", "textable", "templating", "toolchain", "fileio", "paramdoc"},
    {"model", "config", "tolerance"},
    {"fixedpoint"},
    {"netlist", "controllers"},
    {"engines", "metrics", "traces", "plot", "plot_arm", "run"},
    {"analysis", "explore", "compare"},
    {"targets"},
    {"load"},
    {"pipeline"},
    {"stages", "flow", "regenerate", "report_html"},
    {"api"},
    {"cli"},
]


def upward_imports(graph: dict[str, set[str]], layers: list[set[str]]) -> list[str]:
    """Package imports that climb a layer, and packages no layer places."""
    level = {f"fxp_bilateral.{n}": k for k, names in enumerate(layers) for n in names}
    out = [f"{m} has no layer" for m in sorted(graph) if m not in level]
    out += [f"{m} -> {t}" for m in sorted(graph) for t in sorted(graph[m])
            if m in level and t in level and level[t] > level[m]]
    return out


def test_imports_go_down_the_layers() -> None:
    assert upward_imports(package_imports(module_imports(PKG)), LAYERS) == []


def test_the_layer_check_finds_an_upward_import(tmp_path: Path) -> None:
    pkg = tmp_path / "fxp_bilateral"
    for sub in ("analysis", "pipeline_pkg"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "pipeline_pkg" / "p.py").write_text("from ..analysis import a\n")
    (pkg / "analysis" / "a.py").write_text("")
    layers = [{"analysis"}, {"pipeline_pkg"}]
    assert upward_imports(package_imports(module_imports(pkg)), layers) == []
    (pkg / "analysis" / "b.py").write_text("from typing import TYPE_CHECKING\n"
                                           "if TYPE_CHECKING:\n"
                                           "    from ..pipeline_pkg.p import Pipeline\n")
    assert upward_imports(package_imports(module_imports(pkg)), layers) == [
        "fxp_bilateral.analysis -> fxp_bilateral.pipeline_pkg"]
    (pkg / "new.py").write_text("")
    assert "fxp_bilateral.new has no layer" in upward_imports(
        package_imports(module_imports(pkg)), layers)


# --- the quantization rules live in the netlist ---------------------------------------------------
#: files that spell the netlist's steps: engines, emitters, schedulers, cost models, templates
SPELLERS = [*(PKG / "targets" / f for f in ("c.py", "hdl.py", "rtl.py", "rtl_build.py",
                                            "verilog.py", "vhdl.py", "hls.py")),
            *(PKG / "engines" / f for f in ("vm.py", "program.py", "sim.py", "models.py",
                                            "physics.py", "kernel.py")),
            *(PKG / "netlist" / f for f in ("schedule.py", "share.py", "timing.py",
                                            "registers.py", "dsp.py")),
            PKG / "explore" / "cost.py", *sorted((ROOT / "templates").rglob("*.j2"))]
#: what re-deriving a rule looks like: a mode tested or a mode code, the overflow predicate,
#: a rounding bias or a width rule computed on the spot
RULE = re.compile(
    r"\bRound\.|\bOverflow\.|\.rnd\b|\.ovf\b|\bcan_overflow\b|HALF_EVEN|HALF_UP|TRUNCATE\b"
    r"|FXPB_(TRN|RND|SAT|WRAP)\b|1 << \(\w+ - 1\)|width \+ 1\b|width <= 6[34]\b")
#: the one target that spells a mode itself: HLS names each node's ap_fixed<…, Q, O> type
#: (the mode, never a rule derived from it)
MODE_SPELLERS = {PKG / "targets" / "hls.py": re.compile(
    r"\.rnd|\.ovf|Round\.|Overflow\.|HALF_EVEN|HALF_UP|TRUNCATE")}


def rule_lines(files: list[Path]) -> list[str]:
    out = []
    for f in files:
        allowed = MODE_SPELLERS.get(f)
        for k, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#", 1)[0] if f.suffix == ".py" else line
            for m in RULE.finditer(code):
                if allowed is None or not allowed.fullmatch(m.group(0)):
                    out.append(f"{f.name}:{k}: {line.strip()}")
                    break
    return out


def test_no_quantization_rule_outside_the_netlist() -> None:
    assert all(f.is_file() for f in SPELLERS)
    assert rule_lines(SPELLERS) == []


def test_the_rule_check_finds_a_planted_rule(tmp_path: Path) -> None:
    planted = tmp_path / "emitter.py"
    planted.write_text("def bias(c):\n    return 1 << (c.shift - 1) if c.can_overflow else 0\n")
    tmpl = tmp_path / "t.j2"
    tmpl.write_text("#define FXPB_RND 1\n")
    assert len(rule_lines([planted, tmpl])) == 2


# --- one HDL statement model -------------------------------------------------------------------
def test_verilog_and_vhdl_spell_one_statement_model() -> None:
    """Both HDL targets render the statements of targets/rtl.py (built by rtl_build.py)
    through a Dialect; neither language module reads a cell, an op or a schedule."""
    from fxp_bilateral.targets import rtl, verilog, vhdl

    assert issubclass(verilog.VerilogDialect, rtl.Dialect)
    assert issubclass(vhdl.VhdlDialect, rtl.Dialect)
    for mod in ("verilog.py", "vhdl.py"):
        text = (PKG / "targets" / mod).read_text(encoding="utf-8")
        assert "rtl_build.build(" in text
        assert not re.search(r"\bOp\.|\.cells\b|\.sched\b|\.quantizer\b|\bCell\b", text), mod


# --- the targets and the engines render cell programs, not cell ops ------------------------------
_CELL_OPS = ("ADD|SUB|MUL|NEG|CLAMP|ABS|SIGN|MIN|MAX|SELECT|LT|LE|GT|GE|EQ|NE|AND|OR|NOT|TVAL"
             "|TDELTA|TFRAC|SEG")
#: naming a cell op of the graph, or an interpreter opcode of a whole composite cell
CELL_OP = re.compile(rf"\bOp\.({_CELL_OPS})\b|\bP?Code\.(CLAMP|ABS|MIN|MAX|TVAL|TDELTA|TFRAC)\b")
#: in targets/: the op enum itself (nothing there asks what a cell is)
OP_IMPORT = re.compile(r"\bimport\b.*\bOp\b")


def cell_op_lines(files: list[Path], imports: bool = True) -> list[str]:
    return [f"{f.name}:{k}: {line.strip()}" for f in files
            for k, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1)
            if CELL_OP.search(code := line.split("#", 1)[0])
            or (imports and OP_IMPORT.search(code))]


#: the netlist's cost, timing and sharing models: they read the cell programs too
MODELS = [*(PKG / "netlist" / f for f in ("schedule.py", "share.py", "dsp.py", "timing.py",
                                          "csd.py", "registers.py")),
          PKG / "explore" / "cost.py"]


def test_no_target_engine_or_model_names_a_cell_op() -> None:
    """Every target, every engine but the node-by-node reference and the cost, timing and
    sharing models render the cell programs (netlist/ir.py, netlist/ir_float.py); none
    branches on what a cell is (an op added in the netlist needs none of them edited)."""
    targets = sorted((PKG / "targets").glob("*.py"))
    engines = sorted(f for f in (PKG / "engines").glob("*.py") if f.name != "reference.py")
    assert len(targets) > 10 and len(engines) > 6 and all(f.is_file() for f in MODELS)
    assert cell_op_lines(targets) == []
    assert cell_op_lines(engines, imports=False) == []
    assert cell_op_lines(MODELS) == []


def test_the_cell_op_check_finds_a_planted_op(tmp_path: Path) -> None:
    f = tmp_path / "emitter.py"
    f.write_text("from ..model.graph import Op\n\ndef spell(c):\n"
                 "    return '*' if c.op is Op.MUL else '+'\n\nX = Code.CLAMP\n")
    assert len(cell_op_lines([f])) == 3
    assert len(cell_op_lines([f], imports=False)) == 2


# --- generated Python: the statements' writer owns the indentation --------------------------------
#: the modules that spell the kernels' Python source (engines/pysource.py indents it)
SOURCE_SPELLERS = [PKG / "engines" / "kernel.py", PKG / "engines" / "wide.py"]


def indented_literals(files: list[Path]) -> list[str]:
    """String literals (f-strings' text too) that start with spaces or hold a newline
    followed by spaces: source indented by hand. Docstrings are prose, not generated code."""
    out = []
    for f in files:
        tree = ast.parse(f.read_text(encoding="utf-8"))
        docs = {id(n.body[0].value) for n in ast.walk(tree)
                if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef)) and n.body
                and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and id(node) not in docs and re.search(r"(^|\n) {2,}\S", node.value):
                out.append(f"{f.name}:{node.lineno}: {node.value[:40]!r}")
    return out


def test_no_kernel_spelling_indents_by_hand() -> None:
    assert all(f.is_file() for f in SOURCE_SPELLERS)
    assert indented_literals(SOURCE_SPELLERS) == []


def test_the_indentation_check_finds_a_hand_indented_line(tmp_path: Path) -> None:
    f = tmp_path / "spell.py"
    f.write_text('"""Doc\n    indented prose is fine."""\n\ndef s(x):\n'
                 '    return ["if k == 0:", f"    v = {x}"]\n')
    assert len(indented_literals([f])) == 1


# --- the internal specification is not cited -----------------------------------------------------
def spec_citations(files: list[Path]) -> list[str]:
    pat = re.compile(r"SPEC\s*§|\bSPEC \d|STYLE\.md|DEVELOPERS\.md")
    return [f"{f}:{k}" for f in files
            for k, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1)
            if pat.search(line)]


def shipped_texts() -> list[Path]:
    files = [*PKG.rglob("*.py"), *PKG.rglob("*.toml"), *(ROOT / "templates").rglob("*.j2"),
             ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "docs").rglob("*.py"),
             *(ROOT / "generated").rglob("*.*")]
    return [f for f in files if f.is_file() and "__pycache__" not in f.parts]


def test_no_citation_of_the_internal_specification() -> None:
    assert spec_citations(shipped_texts()) == []


@pytest.mark.parametrize("text", ["see SPEC §5", "(SPEC 8)", "as STYLE.md says"])
def test_the_citation_check_finds_a_planted_citation(tmp_path: Path, text: str) -> None:
    f = tmp_path / "x.py"
    f.write_text(f'"""{text}"""\n')
    assert spec_citations([f]) == [f"{f}:1"]


# --- small classes -------------------------------------------------------------------------------
MAX_CLASS_LINES = 150


def long_classes(files: list[Path]) -> list[str]:
    """Classes longer than MAX_CLASS_LINES lines (decorators to the last line)."""
    out = []
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                n = (node.end_lineno or node.lineno) - first + 1
                if n > MAX_CLASS_LINES:
                    out.append(f"{f.name}: {node.name} {n} lines")
    return out


def test_no_class_is_over_150_lines() -> None:
    assert long_classes(sorted(PKG.rglob("*.py"))) == []


def test_the_class_check_finds_a_long_class(tmp_path: Path) -> None:
    f = tmp_path / "big.py"
    f.write_text("class Big:\n" + "    x = 1\n" * MAX_CLASS_LINES)
    assert long_classes([f]) == [f"big.py: Big {MAX_CLASS_LINES + 1} lines"]

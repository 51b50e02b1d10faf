"""``report.html`` of the main job: one self-contained page (figures embedded as data URIs,
no script, no network) built from the stages' results: the verdict, the Fig. 7 pair, the
fixed-point figures, the design table, the stability and transparency analysis, the
controllers side by side, the hardware report, the verification table, the vector coverage
and links to every file of the output folder. The layout is the template
``templates/report/report.html.j2``; every string in it is made here."""

from __future__ import annotations

import base64
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import jinja2

from .analysis.report import friction_note
from .engines.divergence import TEXT_ROWS
from .templating import templates_dir
from .tolerance import largest_judged

if TYPE_CHECKING:
    from .stages.result import FlowResult

TEMPLATE = "report/report.html.j2"


@dataclass(frozen=True)
class Table:
    """Header cells and rows of strings; ``numeric``: the columns aligned right."""

    head: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    numeric: frozenset[int] = frozenset()
    links: frozenset[int] = frozenset()  #: the columns whose cells are relative links


@dataclass(frozen=True)
class Figure:
    title: str
    file: str  #: the PNG in the output folder (the link under the embedded image)
    data_uri: str
    caption: str


@dataclass(frozen=True)
class Section:
    id: str
    title: str
    text: tuple[str, ...] = ()  #: paragraphs
    figures: tuple[Figure, ...] = ()
    tables: tuple[tuple[str, Table], ...] = ()  #: (caption, table)
    pre: str = ""  #: preformatted text (a report as the command line prints it)


@cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(templates_dir())),
                              undefined=jinja2.StrictUndefined, autoescape=True,
                              trim_blocks=True, lstrip_blocks=True,
                              keep_trailing_newline=True)


def _figure(folder: Path, name: str, title: str, caption: str) -> Figure | None:
    f = folder / name
    if not f.is_file():
        return None
    uri = "data:image/png;base64," + base64.b64encode(f.read_bytes()).decode("ascii")
    return Figure(title, name, uri, caption)


def _figures(folder: Path, *specs: tuple[str, str, str]) -> tuple[Figure, ...]:
    return tuple(f for f in (_figure(folder, *s) for s in specs) if f is not None)


def _pages(folder: Path, stem: str, title: str) -> tuple[tuple[str, str, str], ...]:
    """The further pages of a multi-axis figure (``STEM_axesA-B.png``), axis order."""
    import re

    found = []
    for f in folder.glob(f"{stem}_axes*.png"):
        m = re.fullmatch(rf"{re.escape(stem)}_axes(\d+)-(\d+)\.png", f.name)
        if m:
            found.append((int(m[1]), f.name, f"{title}, axes {m[1]}-{m[2]}"))
    return tuple((name, t, "the same, the next axes") for _, name, t in sorted(found))


def _g(x: float, fmt: str = ".4g") -> str:
    return format(x, fmt)


def _metrics_table(res: FlowResult) -> Table:
    """Per scenario (several axes: per scenario and axis, an axis column first) the float and
    fixed figures and the tolerance checks."""
    rows = []
    tol = res.verdict.tolerance
    judged = largest_judged(tol)  # figures/beyond tolerances do not judge these maxima
    fix, flt = res.fixed_sim, res.float_sim
    several = bool(fix.axes)
    cases = [(name, k, fix.axes[name][k].metrics, flt.axes[name][k].metrics)
             for name in fix.traces for k in range(len(fix.axes[name]))] if several else [
        (name, 0, fix.metrics(name), flt.metrics(name)) for name in fix.traces]
    for name, k, m, f in cases:
        force = max(m["fm_diff_max_lsb"], m["fs_diff_max_lsb"])
        rows.append(((name, str(k)) if several else (name,)) + (
                     f"{f['pos_err_rms_um']:.2f}", f"{m['pos_err_rms_um']:.2f}",
                     f"{f['force_err_contact_rms_mN']:.2f}",
                     f"{m['force_err_contact_rms_mN']:.2f}", f"{m['peak_fe_N']:.3f}",
                     f"{m['pos_diff_max_lsb']}" + (" ✗" if judged and m["pos_diff_max_lsb"]
                                                   > tol.adc else ""),
                     f"{force}" + (" ✗" if judged and force > tol.dac else ""),
                     str(m["overflow_count"]), str(m["saturated_steps"]),
                     str(m["adc_saturated_steps"])))
    return Table((("scenario", "axis") if several else ("scenario",)) + (
                  "e_x RMS float [µm]", "e_x RMS fixed [µm]",
                  "e_f contact RMS float [mN]", "e_f contact RMS fixed [mN]", "peak f_e [N]",
                  f"position vs float [ADC LSB] ({f'≤ {tol.adc:g}' if judged else 'not judged'})",
                  f"force vs float [DAC LSB] ({f'≤ {tol.dac:g}' if judged else 'not judged'})",
                  "overflows",
                  "force-saturated steps", "ADC-saturated steps"),
                 tuple(rows), frozenset(range(1 + several, 11 + several)))


def _design_tables(res: FlowResult) -> tuple[tuple[str, Table], ...]:
    d = res.design
    nodes = []
    for n in d.nodes:
        if n.op == "const":
            continue
        rng = "" if n.float_range is None else f"[{n.float_range[0]:+.3e}, " \
                                               f"{n.float_range[1]:+.3e}]"
        nodes.append((n.name, n.op, n.group, n.type, n.round or "", n.overflow or "", rng,
                      "" if n.margin_bits is None else f"{n.margin_bits:.2f}",
                      "" if n.overflow_count is None else str(n.overflow_count), n.doc))
    consts = tuple((c.name, c.type, f"{c.value:.10g}", f"{c.quantized:.10g}",
                    f"{c.rel_error:.2e}") for c in d.constants)
    prods = tuple((p.node, f"{p.a} × {p.b}", f"{p.width_a} × {p.width_b}", str(p.dsp48e))
                  for p in d.products)
    return (
        (f"every node of design {d.design_hash} but the registers (a register holds its "
         "source's type): type ⟨±WL,IWL⟩, modes, float range over every scenario, headroom "
         "(bits) and overflows in the fixed-point closed loops",
         Table(("node", "op", "group", "type", "round", "overflow", "float range",
                "margin [bits]", "overflows", "doc"), tuple(nodes), frozenset({7, 8}))),
        ("constants: exact value, quantized value, relative error",
         Table(("constant", "type", "value", "quantized", "rel. error"), consts,
               frozenset({2, 3, 4}))),
        (f"products: {d.dsp48e_total} DSP48E of {d.dsp48e_budget} (Virtex-5 LX30)",
         Table(("product", "operands", "widths", "DSP48E"), prods, frozenset({2, 3}))),
    )


def _analysis_section(res: FlowResult, folder: Path) -> Section:
    a = res.analysis
    if a is None:
        note = next((n for n in res.notes if "analysis" in n), "not made")
        return Section("stability", "Stability and transparency", (note,))
    every = res.analyses or (a,)
    per_axis = [an.to_json() for an in every]  # each axis serialized once
    data = per_axis[0] if every[0] is a else a.to_json()
    several = len(every) > 1
    cases = tuple(((str(k),) if several else ()) + (
        name, f"{c['K_e']:g}", f"{c['B_e']:g}", f"{c['spectral_radius']:.7f}",
        f"{c['slowest']['freq_hz']:.3g} Hz, ζ {c['slowest']['damping']:.3g}",
        f"{c['least_damped']['freq_hz']:.3g} Hz, ζ {c['least_damped']['damping']:.3g}",
        "yes" if c["stable"] else "NO")
        for k, js in enumerate(per_axis) for name, c in js["cases"].items())
    unstable = [(k, name) for k, js in enumerate(per_axis)
                for name, c in js["cases"].items() if not c["stable"]]
    if unstable:
        where = ", ".join(f"{n} on axis {k}" if several else n for k, n in unstable)
        verdict: tuple[str, ...] = (
            f"unstable: {where} (the sampled linear loop, wall in permanent contact)",)
    else:
        verdict = (f"stable on every scenario{' and every axis' if several else ''}",)
    verdict += tuple(n for n in {friction_note(an): None for an in every} if n)
    text = verdict + tuple(
        f"{a.sensing_label(s)}: η min {t['eta_min']:.4g} at {t['eta_min_hz']:.3g} Hz, "
        f"Re h11 min {t['re_h11_min']:.3g} N·s/m at {t['re_h11_min_hz']:.3g} Hz, "
        f"Llewellyn's criterion {'holds' if t['llewellyn'] else 'fails'}"
        for s, t in data["transparency"].items())
    if several:
        text += ("The transparency figures and the figures are axis 0's; analysis.json holds "
                 "every axis.",)
    return Section(
        "stability", "Stability and transparency", text,
        _figures(folder, ("stiffness_map.png", "stiffness map",
                          "the largest wall stiffness the sampled, quantized loop stays "
                          "stable on, against wall damping"),
                 ("transparency.png", "transparency",
                  "|Z_t/Z_e| (eq. 14), Llewellyn's η (eq. 15) and Re h11 against frequency")),
        (("closed-loop eigenvalues per scenario (the wall in permanent contact)",
          Table((("axis",) if several else ()) + (
              "case", "K_e [N/m]", "B_e [N·s/m]", "spectral radius", "slowest mode",
              "least damped mode", "stable"), cases,
              frozenset({k + several for k in (1, 2, 3)}))),))


def _hw_section(res: FlowResult) -> Section:
    hw = res.hw
    if hw is None:
        return Section("hardware", "Hardware report",
                       (next((n for n in res.notes if "hardware" in n), "not made"),))
    b = hw.budget
    rows = tuple((label, str(getattr(hw, key)), f"{b[key]:,}",
                  f"{100 * getattr(hw, key) / b[key]:.1f} %")
                 for key, label in (("dsp48e", "DSP48E"), ("lut", "LUT (LUT1-6, incl. INV)"),
                                    ("ff", "FF")))
    text: tuple[str, ...] = (
        f"{hw.tool}, synth_xilinx -family xc5v: an estimate, not an ISE result",
        f"logic depth {hw.logic_depth} LUT levels (+{hw.path_carry4} CARRY4), latency "
        f"{hw.latency_cycles} cycles{' per axis' if hw.axes > 1 else ''} at "
        f"{hw.clock_hz / 1e6:g} MHz"
        + (f"; {hw.axes} axes, one every II = {hw.axis_interval} cycles, all out after "
           f"L + (n-1)*II = {hw.axes_latency_cycles} cycles; per-axis memories: {hw.lutram} "
           f"LUT RAM cell(s), {hw.bram} block RAM(s)" if hw.axes > 1 else "")
        + ("; " if hw.axes > 1 else ", ")
        + f"control-rate limit {hw.control_rate_hz / 1e3:.0f} kHz; "
        f"{hw.axes_per_datapath} axes per period{' at most' if hw.axes > 1 else ''}, "
        f"{hw.copies_in_lx30} datapath(s) in the LX30")
    if res.pnr is not None:
        p = res.pnr
        text += (f"placed and routed ({p.nextpnr}) on a Lattice {p.device}: Fmax "
                 f"{p.fmax_mhz:.2f} MHz, slack {p.slack_ns:+.2f} ns at {p.clock_hz / 1e6:g} MHz;"
                 f" critical path {' -> '.join(p.critical_path)} (hw_pnr.txt)",)
    return Section("hardware", "Hardware report (Yosys, Virtex-5 LX30)", text, (),
                   (("resources against the PXI-7841R's XC5VLX30",
                     Table(("resource", "used", "LX30", "share"), rows, frozenset({1, 2, 3}))),))


def _verify_section(res: FlowResult) -> Section:
    v = res.verification
    if v is None:
        rows = tuple((t, "-", "-", "-", "generated, not verified (flow --verify)")
                     for t in res.generated.targets)
        return Section("verification", "Verification",
                       ("the generated code was not built: run fxp-bilateral flow --verify",),
                       (), (("targets", Table(("target", "tool", "set", "steps", "result"),
                                              rows, frozenset({3}))),))
    rows = tuple((r.target, r.tool, r.vector_set,
                  f"{r.steps}" if r.complete else f"{r.steps} of {r.total}",
                  "bit-exact" if r.passed else f"MISMATCH: {r.message}") for r in v.results)
    text = (f"{'every target bit-exact' if v.passed else 'MISMATCH'}: {len(v.results)} runs, "
            f"{v.steps:,} steps checked",) + (
        (f"HLS C++ compiled against the ap_types headers of {v.ap_types.version}",)
        if v.ap_types is not None else ())
    return Section("verification", "Verification", text, (),
                   (("every target, tool and vector set",
                     Table(("target", "tool", "set", "steps", "result"), rows,
                           frozenset({3}))),))


def _coverage_section(res: FlowResult) -> Section:
    """What the golden vectors exercise: per cell that can overflow its steps above and below
    its range, per Boolean its steps true and false (meta.json ``coverage``)."""
    cov = res.vectors.coverage

    def cell(c: int | None) -> str:
        return "unreachable" if c is None else ("NOT covered" if c == 0 else f"{c:,}")
    rows = tuple((n, "saturate/wrap", cell(h), cell(lo)) for n, h, lo in cov.cells)
    rows += tuple((n, "Boolean", cell(t), cell(f)) for n, t, f in cov.booleans)
    return Section("coverage", "Vector coverage", (
        cov.summary(), "steps of all vector sets of every axis in which a cell's rounded result "
        "passed its range above (high) or below (low), or a Boolean was true or false; "
        "unreachable: proven impossible by the range analysis; NOT covered: reachable as "
        "far as the analysis tells, taken by no step (a fault there passes every testbench)"),
        (), (("every cell that can overflow and every Boolean",
              Table(("node", "kind", "high / true", "low / false"), rows,
                    frozenset({2, 3}))),))


def _files_section(res: FlowResult, folder: Path) -> Section:
    rows = []
    for t, files in res.generated.files.items():
        for name in sorted(files):
            rows.append((t, f"generated/{t}/{name}"))
    for name in sorted(res.vectors.files):
        rows.append(("vectors", f"vectors/{name}"))
    for f in sorted(p.name for p in folder.iterdir() if p.is_file() and
                    not p.name.startswith(".") and p.name != "report.html"):
        rows.append(("outputs", f))
    return Section("files", "Files", ("every file of this folder (links relative to it)",),
                   (), (("", Table(("what", "file"), tuple(rows), links=frozenset({1}))),))


def _divergence_table(res: FlowResult) -> tuple[tuple[str, Table], ...]:
    """The worst nodes of fixed against float on the same ADC codes (none: the exact
    engine, not compared)."""
    div = res.fixed_sim.divergence
    if div is None or not div.nodes:
        return ()
    rows = tuple((r.node, f"{r.diff_max_lsb:.4g}", f"{r.share:.2e}",
                  r.scenario + (f" axis {r.axis}" if div.several_axes else ""), str(r.step))
                 for r in div.nodes[:TEXT_ROWS])
    return ((f"where fixed and float part: the {len(rows)} nodes of {len(div.nodes)} with "
             "the largest difference in their own LSB, the fixed-point controller against "
             "the float one fed the same ADC codes (all nodes: metrics_fixed.json)",
             Table(("node", "max diff [its LSB]", "of the float range", "scenario", "step"),
                   rows, frozenset({1, 2, 4}))),)


def sections(res: FlowResult, folder: Path) -> list[Section]:
    v = res.verdict
    fix = res.fixed_sim
    # the verdict line heads the page once (the banner); the summary without it
    rest = res.summary.split("\n", 1)
    summary = rest[1] if rest[0] == v.line() and len(rest) > 1 else res.summary
    div = fix.divergence
    verdict = Section(
        "verdict", "Verdict", (*v.failures, *res.notes,
                               *(div.lines()[:1] if div and div.lines()[0] not in summary
                                 else ())), (),
        (("the fixed-point design against the float reference, every scenario",
          _metrics_table(res)), *_divergence_table(res)), summary)
    fig7 = Section("fig7", "Fig. 7: the three experiments", (
        "float reference (master solid, slave dashed) and the bit-accurate controller (float "
        "dotted; bottom row: fixed minus float position in ADC LSB)",), _figures(
        folder, ("fig7.png", "float reference", "positions and forces, float controller"),
        *_pages(folder, "fig7", "float reference"),
        ("fig7_fixed.png", f"fixed-point design {fix.design_hash}",
         "the same with the bit-accurate controller, the float reference in black"),
        *_pages(folder, "fig7_fixed", f"fixed-point design {fix.design_hash}"),
        ("arm.png", "the planar2 arm",
         "end-effector paths in the plane (master solid, slave dashed, walls grey) and the "
         "hand's and the walls' Cartesian forces, float reference")))
    d = res.design
    design = Section("design", "Fixed-point design", (
        f"design {d.design_hash}, engine {d.engine}, widest exact intermediate "
        f"{d.max_exact_bits} bits; HDL datapath: latency {d.hdl_latency_cycles} cycles, "
        f"{d.hdl_stages} stages; overflows in the closed loops: {d.overflow_count}",), (),
        _design_tables(res))
    cmp = res.comparison
    compare = Section("compare", "Controllers side by side",
                      ("each controller with its own default design, fixed point, closed "
                       "loop", *(f"left out: {n}: {why}" for n, why in cmp.left_out)),
                      _figures(folder, ("compare.png", "controllers side by side",
                                        "one line style per controller")), (), cmp.table())
    return [verdict, fig7, design, _analysis_section(res, folder), compare, _hw_section(res),
            _verify_section(res), _coverage_section(res), _files_section(res, folder)]


def render_report(res: FlowResult, folder: Path) -> str:
    """The page for the results ``res`` whose files are in ``folder``."""
    title = f"fxp-bilateral flow: {res.design.design_hash}"
    controller = res.comparison.controllers[0].title  # this flow's own controller
    return _environment().get_template(TEMPLATE).render(
        title=title, controller=controller, ok=res.verdict.ok and res.ok,
        verdict=res.verdict.line(), sections=sections(res, folder))


def write_report(res: FlowResult, folder: Path) -> Path:
    f = Path(folder) / "report.html"
    f.write_text(render_report(res, folder), encoding="utf-8")
    return f

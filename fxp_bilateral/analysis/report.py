"""The analysis of one pipeline: stability per scenario, the stiffness map, transparency and
passivity (paper eqs. 12–15, 22), and limit cycles at rest; JSON, text and figures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..engines.sim import Model, values_at_end
from ..fixedpoint.design import Design
from ..params import Scenario
from ..pipeline import Pipeline
from .limit_cycle import OFFSET_LSB, TAIL_S, RestCase, rest_cases
from .linear import ControllerSS, Sensing, constant_values, controller_ss, is_linear
from .plant import closed_loop
from .stability import Spectrum
from .stiffness import K_MAX, MapPoint, format_map, stiffness_map
from .twoport import TwoPort, two_port, wall_impedance

#: the frequency grid of the two-port: 0.1 Hz .. 10 kHz, 60 points per decade
FREQ_HZ = np.logspace(-1.0, 4.0, 301)
#: frequencies at which the report quotes Z_t/Z_e [Hz]
QUOTE_HZ = (1.0, 10.0, 100.0)
#: η counts as below 1 when η < 1 − ETA_TOL (the transparency-optimized ideal is η ≡ 1)
ETA_TOL = 1e-6
#: the word length of the narrow design whose limit cycles are reported by default
NARROW_WL = 22


@dataclass(frozen=True)
class Case:
    """One scenario's environment in permanent contact (free: the hand alone)."""

    scenario: Scenario
    spectrum: Spectrum
    radius_exact: float  #: the same loop with exact constants

    def to_json(self) -> dict[str, Any]:
        sc = self.scenario
        out: dict[str, Any] = {"K_h": sc.K_h, "B_h": sc.B_h, "contact": sc.x_w is not None,
                               "K_e": sc.K_e if sc.x_w is not None else 0.0,
                               "B_e": sc.B_e if sc.x_w is not None else 0.0}
        out |= self.spectrum.to_json()
        out["spectral_radius_exact"] = float(f"{self.radius_exact:.10g}")
        return out


@dataclass(frozen=True)
class Analysis:
    """Everything ``fxp-bilateral analyze`` reports."""

    pipe: Pipeline
    quantized: bool
    ctrl: ControllerSS
    cases: list[Case]
    hand: tuple[float, float]  #: (K_h, B_h) of the stiffness map
    smap: list[MapPoint]
    twoports: dict[Sensing, TwoPort]  #: by sensing
    walls: list[Scenario]
    rest: list[RestCase]
    narrow: str  #: the narrow design's label, or why it was refused
    #: a nonlinear graph: per scenario its operating point's time and what each nonlinear
    #: node was taken as there (the map, the two-port and the rest use ``reference``'s)
    linearized: dict[str, tuple[float, tuple[tuple[str, str], ...]]] | None = None
    reference: str = ""

    # --- transparency figures -------------------------------------------------------------
    def transparency_json(self, tp: TwoPort) -> dict[str, Any]:
        eta = tp.eta
        i, j = int(np.argmin(eta)), int(np.argmin(tp.h11.real))
        M_c = self.pipe.cfg.params.controller.M_c
        k1 = int(np.argmin(np.abs(FREQ_HZ - 1.0)))
        walls = {}
        for w in self.walls:
            ratio = tp.Z_t(w.K_e, w.B_e) / wall_impedance(tp.omega, w.K_e, w.B_e)
            db = 20 * np.log10(np.abs(ratio))
            inside = np.abs(db) <= 3.0
            band = None if not inside[0] else float(
                FREQ_HZ[len(inside) - 1 if inside.all() else int(np.argmin(inside)) - 1])
            quote = {}
            for f in QUOTE_HZ:
                k = int(np.argmin(np.abs(FREQ_HZ - f)))
                quote[f"{f:g}"] = {"abs": _g(abs(ratio[k])),
                                   "phase_deg": _g(float(np.degrees(np.angle(ratio[k]))))}
            walls[w.name] = {"K_e": w.K_e, "B_e": w.B_e, "Zt_over_Ze": quote,
                             "band_3dB_hz": None if band is None else _g(band)}
        return {
            "eta_min": _g(float(eta[i])), "eta_min_hz": _g(float(FREQ_HZ[i])),
            "re_h11_min": _g(float(tp.h11.real[j])), "re_h11_min_hz": _g(float(FREQ_HZ[j])),
            # absolutely stable on the grid: the same thresholds as the two band lists
            "llewellyn": bool(eta.min() >= 1.0 - ETA_TOL and tp.h11.real.min() >= 0.0),
            "eta_below_1_hz": _bands(eta < 1.0 - ETA_TOL),
            "re_h11_negative_hz": _bands(tp.h11.real < 0.0),
            "h_at_1hz": {k: [_g(float(v[k1].real)), _g(float(v[k1].imag))] for k, v in
                         (("h11", tp.h11), ("h12", tp.h12), ("h21", tp.h21), ("h22", tp.h22))},
            "h11_over_Zc_at_1hz": _g(float(abs(tp.h11[k1] / (2 * M_c * 1j * tp.omega[k1])))),
            "walls": walls}

    def to_json(self) -> dict[str, Any]:
        p = self.pipe.cfg.params
        stable_walls = {}
        obs = [m for m in self.smap if m.sensing == "observer"
               and m.delay_steps == p.controller.delay_steps]
        for w in self.walls:
            near = min(obs, key=lambda m: abs(m.B_e - w.B_e))
            stable_walls[w.name] = {"K_e": w.K_e, "B_e": w.B_e, "map_B_e": near.B_e,
                                    "K_e_max": near.to_json()["K_e_max"]}
        return {
            "constants": "quantized" if self.quantized else "exact",
            "design_hash": self.pipe.design.hash if self.quantized else None,
            "delay_steps": p.controller.delay_steps, "control_period_s": p.controller.Ts,
            "model": {"order": self.ctrl.n, "states": list(self.ctrl.states),
                      "inputs": list(self.ctrl.inputs), "outputs": list(self.ctrl.outputs)},
            "cases": {c.scenario.name: c.to_json() for c in self.cases},
            "stiffness_map": [m.to_json() for m in self.smap],
            "stiffness_search": {"K_h": self.hand[0], "B_h": self.hand[1],
                                 "K_e_upper": K_MAX, "walls": stable_walls},
            "transparency": {s: self.transparency_json(tp) for s, tp in self.twoports.items()},
            "limit_cycles": [r.to_json() for r in self.rest],
            "narrow_design": self.narrow,
            **({} if self.linearized is None else {"linearized": {
                "reference_scenario": self.reference,
                "scenarios": {name: {"t_s": t, "nodes": dict(nodes)}
                              for name, (t, nodes) in self.linearized.items()}}}),
        }

    # --- text ---------------------------------------------------------------------------
    def format(self) -> str:
        data = self.to_json()
        lines = [f"linear model from the graph: {self.ctrl.n} controller states, constants "
                 f"{data['constants']}"
                 + (f" (design {data['design_hash']})" if self.quantized else "")
                 + f", delay {data['delay_steps']} period(s)"]
        if self.linearized is not None:
            lines.append(f"the graph is not linear: linearized at each scenario's operating "
                         f"point (the float reference at the end of its longest hold); the "
                         f"stiffness map, the two-port and the rest cases at "
                         f"{self.reference}'s")
            for name, (t, nodes) in self.linearized.items():
                lines.append(f"  {name} at t = {t:g} s: "
                             + ", ".join(f"{n} {w}" for n, w in nodes))
        lines += ["",
                 f"{'case':8s} {'K_e':>8s} {'B_e':>5s} {'radius':>10s} {'slowest':>22s} "
                 f"{'least damped':>24s}"]
        for name, c in data["cases"].items():
            s, d = c["slowest"], c["least_damped"]
            lines.append(
                f"{name:8s} {c['K_e']:8g} {c['B_e']:5g} {c['spectral_radius']:10.7f} "
                f"{_mode(s):>22s} {_mode(d):>24s}")
        lines += ["", f"stiffness map: largest stable K_e [N/m] (hand K_h = {self.hand[0]:g}, "
                  f"B_h = {self.hand[1]:g})", format_map(self.smap), ""]
        for s, t in data["transparency"].items():
            walls = ", ".join(
                f"{n} |Z_t/Z_e| " + " / ".join(f"{v['abs']:.3g}" for v in w["Zt_over_Ze"].values())
                + " at " + " / ".join(w["Zt_over_Ze"]) + " Hz" for n, w in t["walls"].items())
            lines.append(f"{s:8s}: eta min {t['eta_min']:.4g} at {t['eta_min_hz']:.3g} Hz, "
                         f"Re h11 min {t['re_h11_min']:.3g} at {t['re_h11_min_hz']:.3g} Hz, "
                         f"Llewellyn {'holds' if t['llewellyn'] else 'fails'}; {walls}")
        lines += ["", f"at rest ({len(self.rest)} runs, offset {OFFSET_LSB:g} ADC LSB; amplitude "
                  f"= (max-min)/2 over the last {TAIL_S:g} s):",
                  f"{'design':10s} {'case':6s} {'verdict':12s} {'ADC m/s':>9s} {'DAC m/s':>11s} "
                  f"{'period':>14s} {'rest err':>8s} {'ovf':>5s}"]
        for r in self.rest:
            per = "-" if r.period_steps is None else (
                f"{r.period_steps:.0f} st" + ("" if r.period_exact else " ~"))
            lines.append(
                f"{r.design:10s} {r.case:6s} {r.verdict:12s} "
                f"{r.amplitude_adc_lsb[0]:4g}/{r.amplitude_adc_lsb[1]:<4g} "
                f"{r.amplitude_dac_lsb[0]:5g}/{r.amplitude_dac_lsb[1]:<5g} {per:>14s} "
                f"{r.rest_error_adc_lsb:8.2f} {r.overflow_count:5d}")
        return "\n".join(lines)

    # --- figures ------------------------------------------------------------------------
    def plot_stiffness(self, path: Path) -> None:
        """K_e_max against B_e per sensing and delay; the scenarios' walls as points."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plot import save_png

        fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
        fig.patch.set_facecolor("white")
        styles = {("observer", 0): ("C0", "-"), ("observer", 1): ("C0", "--"),
                  ("ideal", 0): ("C3", "-"), ("ideal", 1): ("C3", "--")}
        top = 1e9
        for (s, d), (color, ls) in styles.items():
            pts = sorted((m for m in self.smap if m.sensing == s and m.delay_steps == d),
                         key=lambda m: m.B_e)
            if not pts:
                continue
            b = [m.B_e for m in pts]
            k = [top if m.K_e_max is None else max(m.K_e_max, 1.0) for m in pts]
            ax.plot(b, k, ls, color=color, marker="o", ms=4,
                    label=f"{'observer (eq. 54)' if s == 'observer' else 'ideal sensing'}, "
                          f"delay {d}")
            for bb, m in zip(b, pts, strict=True):
                if m.K_e_max is None:
                    ax.plot([bb], [top], marker="^", color=color, ms=7)
        for w in self.walls:
            ax.plot([w.B_e], [w.K_e], "k*", ms=10)
            ax.annotate(f" {w.name} wall", (w.B_e, w.K_e), fontsize=8)
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_yscale("log")
        ax.set_ylim(1e2, 3e9)
        ax.set_xlabel("wall damping B_e [N·s/m]")
        ax.set_ylabel("largest stable K_e [N/m]")
        ax.set_title("stiffness map (stable below the line; ▲: stable up to 1e9 N/m)",
                     fontsize=9)
        ax.grid(True, which="both", lw=0.4, alpha=0.6)
        ax.legend(fontsize=7, loc="lower right")
        save_png(fig, path)

    def plot_transparency(self, path: Path) -> None:
        """|Z_t/Z_e| for the scenarios' walls, Llewellyn's η and Re{h11}, against frequency."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plot import save_png

        fig, axes = plt.subplots(3, 1, figsize=(6.4, 7.6), sharex=True, dpi=110)
        fig.patch.set_facecolor("white")
        f = FREQ_HZ
        for s, tp in self.twoports.items():
            ls = "-" if s == "observer" else "--"
            for i, w in enumerate(self.walls):
                r = np.abs(tp.Z_t(w.K_e, w.B_e) / wall_impedance(tp.omega, w.K_e, w.B_e))
                axes[0].semilogx(f, 20 * np.log10(r), ls, color=f"C{i}", lw=1.2,
                                 label=f"{w.name} wall ({s})")
            axes[1].semilogx(f, tp.eta - 1.0, ls, color="k", lw=1.2, label=f"η − 1 ({s})")
            axes[2].semilogx(f, tp.h11.real, ls, color="k", lw=1.2, label=f"Re h11 ({s})")
        axes[0].axhline(0.0, color="0.5", lw=0.8)
        axes[0].set_ylabel("|Z_t/Z_e| [dB]")
        axes[0].set_ylim(-40, 40)
        axes[0].set_title("transmitted impedance (eq. 14) against the wall's", fontsize=9)
        axes[1].axhline(0.0, color="C3", lw=0.8, label="η = 1 (needs η ≥ 1)")
        axes[1].set_yscale("symlog", linthresh=1e-4)
        axes[1].set_ylabel("Llewellyn η(ω) − 1 (eq. 15)")
        axes[2].axhline(0.0, color="C3", lw=0.8)
        axes[2].set_yscale("symlog", linthresh=1e-3)
        axes[2].set_ylabel("Re h11 [N·s/m]")
        axes[2].set_xlabel("frequency [Hz]")
        for ax in axes:
            ax.grid(True, which="both", lw=0.4, alpha=0.6)
            ax.legend(fontsize=7, loc="best")
        save_png(fig, path)


def _bands(mask: np.ndarray) -> list[list[float]]:
    """The frequency intervals [first, last grid point] where ``mask`` holds [Hz]."""
    out: list[list[float]] = []
    k = 0
    while k < len(mask):
        if mask[k]:
            j = k
            while j + 1 < len(mask) and mask[j + 1]:
                j += 1
            out.append([_g(float(FREQ_HZ[k]), 4), _g(float(FREQ_HZ[j]), 4)])
            k = j
        k += 1
    return out


def _g(x: float, digits: int = 6) -> float:
    return float(f"{x:.{digits}g}")


def _mode(m: dict[str, Any]) -> str:
    return f"|z| {m['abs']:.6f} {m['freq_hz']:.3g} Hz ζ {m['damping']:.3g}"


def analyze(pipe: Pipeline, exact: bool = False, narrow_wl: int | None = NARROW_WL,
            limit_cycles: bool = True) -> Analysis:
    """The whole analysis of the pipeline's design (``exact``: constants at their exact
    values in the linear model; ``narrow_wl``: also the limit cycles of the design with every
    data node at that word length, as ``sweep`` builds it; None: not)."""
    p = pipe.cfg.params
    g = pipe.graph
    design: Design | None = None if exact else pipe.design
    consts = constant_values(g, design)
    exact_consts = constant_values(g, None)
    walls = [sc for sc in pipe.scenarios if sc.x_w is not None]
    hand_sc = walls[0] if walls else pipe.scenarios[0]
    hand = (hand_sc.K_h, hand_sc.B_h)
    points = {} if is_linear(g) else {sc.name: operating_point(pipe, sc)
                                      for sc in pipe.scenarios}
    ref_at = points[hand_sc.name][1] if points else None
    ctrl = controller_ss(g, consts, at=ref_at)
    # the controller as built (its own force estimates, if any)
    ctrls = {Sensing.OBSERVER: ctrl}
    if {q for _, q in g.estimates} == {"f_h", "f_e"}:  # it names them: ideal sensing too
        ctrls[Sensing.IDEAL] = controller_ss(g, consts, Sensing.IDEAL, at=ref_at)
    cases = []
    linearized: dict[str, tuple[float, tuple[tuple[str, str], ...]]] = {}
    for sc in pipe.scenarios:
        wall = sc.x_w is not None
        K_e, B_e = (sc.K_e, sc.B_e) if wall else (0.0, 0.0)
        at = points[sc.name][1] if points else None
        c_sc = controller_ss(g, consts, at=at) if points else ctrl
        c_exact = c_sc if exact else controller_ss(g, exact_consts, at=at)
        if points:
            linearized[sc.name] = (points[sc.name][0], c_sc.linearized)
        A = closed_loop(p, c_sc, sc.K_h, sc.B_h, K_e, B_e).A
        A0 = closed_loop(p, c_exact, sc.K_h, sc.B_h, K_e, B_e).A
        cases.append(Case(sc, Spectrum.of(A, p.controller.Ts),
                          float(np.abs(np.linalg.eigvals(A0)).max())))
    smap = stiffness_map(p, ctrls, *hand)
    omega = 2 * np.pi * FREQ_HZ
    tps = {s: two_port(p, c, omega) for s, c in ctrls.items()}
    rest: list[RestCase] = []
    narrow = ""
    if limit_cycles:
        models: list[tuple[str, Model | Design]] = [("float", pipe.float_model),
                                                     ("design", pipe.design)]
        if narrow_wl is not None:
            from ..explore.sweep import data_nodes, design_with

            nd = design_with(pipe, {n: narrow_wl for n in data_nodes(pipe)}, f"wl{narrow_wl}")
            if isinstance(nd, Design):
                models.append((f"wl{narrow_wl}", nd))
                narrow = f"wl{narrow_wl}"
            else:
                narrow = f"wl{narrow_wl} refused: {nd}"
        rest = rest_cases(p, pipe.scenarios, models, ctrl)
    return Analysis(pipe, not exact, ctrl, cases, hand, smap, tps, walls, rest, narrow,
                    linearized if points else None, hand_sc.name if points else "")


def operating_step(sc: Scenario, Ts: float) -> int:
    """The step at the end of the scenario's longest hold (the hand at rest; the last step
    when it has none): where a nonlinear controller is linearized."""
    t, best, end = 0.0, -1.0, sc.duration
    x = 0.0
    for d, target in sc.trajectory:
        t += d
        if (target is None or target == x) and d > best:
            best, end = d, t
        x = x if target is None else target
    return max(0, min(sc.steps(Ts), int(round(end / Ts))) - 1)


def operating_point(pipe: Pipeline, sc: Scenario) -> tuple[float, dict[str, float]]:
    """(time, every node's value) of the float reference at the scenario's operating step."""
    k = operating_step(sc, pipe.cfg.params.controller.Ts)
    (run,) = pipe.float_runs([sc])
    assert run.codes is not None
    return (k + 1) * pipe.cfg.params.controller.Ts, values_at_end(pipe.float_model,
                                                                  run.codes[: k + 1])

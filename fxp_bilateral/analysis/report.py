"""The analysis of one pipeline: stability per scenario, the stiffness map, transparency and
passivity (paper eqs. 12–15, 22), and limit cycles at rest; JSON, text and figures."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..engines.sim import Model, values_at_end
from ..errors import UserError
from ..fixedpoint.design import Design
from ..params import Params, Scenario
from ..run import Run
from ..textable import table
from .arm import Pose, joint_pose, stand_in
from .figures import stiffness_figure, transparency_figure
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
#: |η − 1| below this is round-off of η ≡ 1 (figures draw it as 0)
ROUND_OFF = 1e-9

if TYPE_CHECKING:
    from matplotlib.figure import Figure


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

    pipe: Run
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
    #: a joint of the planar2 arm: each scenario's pose and what the joint sees there
    poses: tuple[Pose, ...] | None = None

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
            "plant_coulomb_friction_N": p.plant.f_coulomb, "coulomb_friction_modelled": False,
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
                "scenarios": {name: {"t_s": round(t, 12), "nodes": dict(nodes)}
                              for name, (t, nodes) in self.linearized.items()}}}),
            **({} if self.poses is None else {"arm_poses": [x.to_json() for x in self.poses]}),
        }

    # --- text ---------------------------------------------------------------------------
    def format(self) -> str:
        """The text report (analysis.txt): :func:`format_analysis`."""
        return format_analysis(self)

    def sensing_label(self, sensing: str) -> str:
        """How figures and text name a sensing: the graph's force estimates are observers
        (eq. 54 for the built-in controllers); a graph without any runs as built."""
        if sensing == "ideal":
            return "ideal force sensing"
        if "ideal" not in self.twoports:
            return "as built (no force estimates)"
        from ..controllers import BUILTIN

        builtin = self.pipe.cfg.params.controller.name in BUILTIN
        return "observer (eq. 54)" if builtin else "observer (the graph's estimates)"

    # --- figures ------------------------------------------------------------------------
    def plot_stiffness(self, path: Path) -> None:
        from ..plot import save_png

        save_png(self.stiffness_figure(), path)

    def stiffness_figure(self) -> Figure:
        """K_e_max against B_e per sensing and delay (:func:`.figures.stiffness_figure`)."""
        return stiffness_figure(self.smap, self.walls, self.sensing_label)

    def plot_transparency(self, path: Path) -> None:
        from ..plot import save_png

        save_png(self.transparency_figure(), path)

    def transparency_figure(self) -> Figure:
        """|Z_t/Z_e| for the scenarios' walls, Llewellyn's η and Re{h11}, against frequency
        (:func:`.figures.transparency_figure`)."""
        return transparency_figure(self.twoports, self.walls, self.sensing_label, FREQ_HZ,
                                   ROUND_OFF)



def friction_note(a: Analysis) -> str:
    """What the linear model leaves out: the plant's Coulomb friction (empty without it)."""
    f = a.pipe.cfg.params.plant.f_coulomb
    if not f > 0:
        return ""
    return (f"the plant's Coulomb friction (f_coulomb = {f:g} N per motor) is not in the "
            "linear model: the figures are the frictionless loop's (friction dissipates "
            "where the loop moves, so a loop called unstable here may settle in the "
            "simulation)")


def format_analysis(a: Analysis) -> str:
    """An analysis as text: the linearization, per scenario the spectrum, the stiffness map,
    the walls' transparency, the limit cycles at rest and the narrow design."""
    data = a.to_json()
    lines = [f"linear model from the graph: {a.ctrl.n} controller states, constants "
             f"{data['constants']}"
             + (f" (design {data['design_hash']})" if a.quantized else "")
             + f", delay {data['delay_steps']} period(s)"]
    note = friction_note(a)
    if note:
        lines.append(note)
    if a.poses is not None:
        lines.append("planar2 joint: linearized at each scenario's pose (the float "
                     "reference at the end of its longest hold), the joint's own mass "
                     "M_kk/l_k^2 and the hand and walls it sees (J^T K J)_kk/l_k^2; the "
                     "coupling is left to the observers (the simulation keeps it); no "
                     "rest cases")
        for x in a.poses:
            lines.append(f"  {x.scenario} at t = {x.t_s:g} s: m_m {x.m_m:.4g} kg, m_s "
                         f"{x.m_s:.4g} kg, coupling {x.coupling:.3f}, K_h {x.K_h:.4g}, "
                         f"K_e {x.K_e:.4g} N/m")
    if a.linearized is not None:
        lines.append(f"the graph is not linear: linearized at each scenario's operating "
                     f"point (the float reference at the end of its longest hold); the "
                     f"stiffness map, the two-port and the rest cases at "
                     f"{a.reference}'s")
        for name, (t, nodes) in a.linearized.items():
            lines.append(f"  {name} at t = {t:g} s: "
                         + ", ".join(f"{n} {w}" for n, w in nodes))
    lines.append("")
    rows: list[tuple[str, ...]] = [("case", "K_e", "B_e", "radius", "slowest |z|", "Hz",
                                    "ζ", "least damped |z|", "Hz", "ζ")]
    for name, c in data["cases"].items():
        rows.append((name, f"{c['K_e']:g}", f"{c['B_e']:g}", f"{c['spectral_radius']:.7f}",
                     *_mode(c["slowest"]), *_mode(c["least_damped"])))
    lines += table(rows, "lrrrrrrrrr")
    lines += ["", f"stiffness map: largest stable K_e [N/m] (hand K_h = {a.hand[0]:g}, "
              f"B_h = {a.hand[1]:g}; 'stable to 1e9': no edge below the search's top)",
              format_map(a.smap, {} if "ideal" in a.twoports else {"observer": "as built"}),
              ""]
    for s, t in data["transparency"].items():
        walls = ", ".join(
            f"{n} |Z_t/Z_e| " + " / ".join(f"{v['abs']:.3g}" for v in w["Zt_over_Ze"].values())
            + " at " + " / ".join(w["Zt_over_Ze"]) + " Hz" for n, w in t["walls"].items())
        lines.append(f"{a.sensing_label(s)}: eta min {t['eta_min']:.4g} at "
                     f"{t['eta_min_hz']:.3g} Hz, Re h11 min {t['re_h11_min']:.3g} at "
                     f"{t['re_h11_min_hz']:.3g} Hz, Llewellyn "
                     f"{'holds' if t['llewellyn'] else 'fails'}; {walls}")
    lines += ["", f"at rest ({len(a.rest)} runs, offset {OFFSET_LSB:g} ADC LSB; amplitude "
              f"= (max-min)/2 over the last {TAIL_S:g} s):"]
    rows = [("design", "case", "verdict", "ADC m/s", "DAC m/s", "period", "rest err", "ovf")]
    for r in a.rest:
        per = "-" if r.period_steps is None else (
            f"{r.period_steps:.0f} st" + ("" if r.period_exact else " ~"))
        rows.append((r.design, r.case, r.verdict,
                     f"{r.amplitude_adc_lsb[0]:g}/{r.amplitude_adc_lsb[1]:g}",
                     f"{r.amplitude_dac_lsb[0]:g}/{r.amplitude_dac_lsb[1]:g}", per,
                     f"{r.rest_error_adc_lsb:.2f}", str(r.overflow_count)))
    lines += table(rows, "lllrrrrr") if a.rest else []
    return "\n".join(lines)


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


def _mode(m: dict[str, Any]) -> tuple[str, str, str]:
    return f"{m['abs']:.6f}", f"{m['freq_hz']:.3g}", f"{m['damping']:.3g}"


def analyze(pipe: Run, exact: bool = False, narrow_wl: int | None = NARROW_WL,
            limit_cycles: bool = True, arm: ArmJoint | None = None) -> Analysis:
    """The whole analysis of the pipeline's design (``exact``: constants at their exact
    values in the linear model; ``narrow_wl``: also the limit cycles of the design with every
    data node at that word length, as ``sweep`` builds it; None: not). One axis pair; a
    device of several: :func:`analyze_axes` (``arm``: a planar2 joint's poses, per-scenario
    plants and operating points, :func:`_arm_joints`)."""
    if pipe.cfg.params.axes.n > 1:
        raise UserError(f"{pipe.cfg.source}: [axes] n = {pipe.cfg.params.axes.n}: analyze() "
                        "takes one axis pair; analyze_axes() analyzes every axis")
    p = pipe.cfg.params
    g = pipe.graph
    design: Design | None = None if exact else pipe.design
    consts = constant_values(g, design)
    exact_consts = constant_values(g, None)
    walls = [sc for sc in pipe.scenarios if sc.x_w is not None]
    hand_sc = walls[0] if walls else pipe.scenarios[0]
    hand = (hand_sc.K_h, hand_sc.B_h)
    points = {} if is_linear(g) else (arm.points if arm is not None else {
        sc.name: operating_point(pipe, sc) for sc in pipe.scenarios})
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
        p_sc = p if arm is None else arm.plants[sc.name]
        A = closed_loop(p_sc, c_sc, sc.K_h, sc.B_h, K_e, B_e).A
        A0 = closed_loop(p_sc, c_exact, sc.K_h, sc.B_h, K_e, B_e).A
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
                    linearized if points else None, hand_sc.name if points else "",
                    None if arm is None else arm.poses)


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


def operating_point(pipe: Run, sc: Scenario) -> tuple[float, dict[str, float]]:
    """(time, every node's value) of the float reference at the scenario's operating step."""
    k = operating_step(sc, pipe.cfg.params.controller.Ts)
    (run,) = pipe.float_runs([sc])
    assert run.codes is not None
    return (k + 1) * pipe.cfg.params.controller.Ts, values_at_end(pipe.float_model,
                                                                  run.codes[: k + 1])


def axis_pipeline(pipe: Run, k: int) -> Run:
    """The single-axis pipeline of axis ``k`` of a device of several axes: the axis's plant
    and scenario values, the device's one controller graph and design."""
    return pipe.with_params(pipe.cfg.params.axis(k), k)


@dataclass(frozen=True)
class AxesAnalysis:
    """The analysis of every axis pair of a device (axis 0 first): a sequence of
    :class:`Analysis`, the worst axis of each stability figure, and analysis.json's
    ``{"axes": [...]}``."""

    axes: tuple[Analysis, ...]

    def __len__(self) -> int:
        return len(self.axes)

    def __getitem__(self, k: int) -> Analysis:
        return self.axes[k]

    def __iter__(self) -> Iterator[Analysis]:
        return iter(self.axes)

    def worst(self) -> dict[str, dict[str, Any]]:
        """Per scenario the largest spectral radius over the axes, its axis, and whether
        the loop is stable there on every axis (as summary.txt and report.html give it)."""
        return {n: {"spectral_radius": r, "axis": k, "stable": ok}
                for n, (r, k, ok) in worst_cases(self.axes).items()}

    def to_json(self) -> dict[str, Any]:
        return {"axes": [a.to_json() for a in self.axes], "worst": self.worst()}

    def format(self) -> str:
        return "\n\n".join(f"axis {k}:\n{a.format()}" for k, a in enumerate(self.axes))


def worst_cases(analyses: Sequence[Analysis]) -> dict[str, tuple[float, int, bool]]:
    """Per scenario (axis 0's order): the largest spectral radius over the axes, the axis it
    is on (the first of equals) and whether the loop is stable there on every axis."""
    out: dict[str, tuple[float, int, bool]] = {}
    for k, an in enumerate(analyses):
        for c in an.cases:
            name, r = c.scenario.name, c.spectrum.radius
            if name not in out or r > out[name][0]:
                out[name] = (r, k, c.spectrum.stable)
    return {n: (r, k, r < 1.0) for n, (r, k, _) in out.items()}


def analyze_axes(pipe: Run, exact: bool = False, narrow_wl: int | None = NARROW_WL,
                 limit_cycles: bool = True) -> list[Analysis]:
    """The analysis of every axis pair (independent axes: each its own plant, hand, walls
    and scenarios under the one design), axis 0 first; one axis: ``[analyze(pipe)]``."""
    n = pipe.cfg.params.axes.n
    if n == 1:
        return [analyze(pipe, exact, narrow_wl, limit_cycles)]
    if pipe.cfg.params.axes.plant == "planar2":
        return [analyze(one, exact, narrow_wl, False, joint) for one, joint in _arm_joints(pipe)]
    return [analyze(axis_pipeline(pipe, k), exact, narrow_wl, limit_cycles) for k in range(n)]


@dataclass(frozen=True)
class ArmJoint:
    """A planar2 joint's linearization (:mod:`.arm`): per scenario its pose, the plant at
    that pose and (a nonlinear graph) the controller's operating point."""

    poses: tuple[Pose, ...]
    plants: dict[str, Params]
    points: dict[str, tuple[float, dict[str, float]]]


def _arm_joints(pipe: Run) -> list[tuple[Run, ArmJoint]]:
    """Each joint's single-axis pipeline (the device's graph and design; scenarios as the
    joint sees them at their poses; the plant at the hand scenario's pose) and its
    :class:`ArmJoint`. Poses and operating points come from the device's float closed loop."""
    import dataclasses

    p = pipe.cfg.params
    Ts = p.controller.Ts
    runs = {r.key: r for r in pipe.float_runs()}
    linear = is_linear(pipe.graph)
    out = []
    for k in range(p.axes.n):
        poses, scs, plants, points = [], [], {}, {}
        for sc in p.scenarios:
            i = operating_step(sc, Ts)
            ph = [runs[(sc.name, j)].phys for j in range(p.axes.n)]
            assert all(x is not None for x in ph)
            pose = joint_pose(p, k, sc, (i + 1) * Ts, (ph[0][i, 0], ph[1][i, 0]),  # type: ignore[index]
                              (ph[0][i, 1], ph[1][i, 1]))  # type: ignore[index]
            one, s = stand_in(p, k, pose, sc)
            poses.append(pose)
            scs.append(s)
            plants[sc.name] = dataclasses.replace(one, scenarios=())
            if not linear:
                codes = runs[(sc.name, k)].codes
                assert codes is not None
                points[sc.name] = ((i + 1) * Ts, values_at_end(
                    pipe.float_model.at_axis(k), codes[: i + 1]))
        walls = [s for s in scs if s.x_w is not None]
        ref = (walls or scs)[0].name
        params = dataclasses.replace(plants[ref], scenarios=tuple(scs))
        out.append((pipe.with_params(params, k), ArmJoint(tuple(poses), plants, points)))
    return out

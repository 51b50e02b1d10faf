"""Quantization effects the linear model cannot show: limit cycles and dead bands at rest.

The closed loop of the project's engine (ADC and DAC quantization; for a fixed-point design
every node's rounding) runs from rest with a small offset: the operator's hand moves by
``offset_lsb`` ADC LSB in 5 ms and holds, in free motion or against a wall placed
``wall_lsb`` ADC LSB behind the rest point (so that the slave rests in contact, preloaded).
A linear stable loop would settle at its equilibrium x_eq (master and slave), solved from the
sampled closed loop of :mod:`.plant` with the controller's linear model — for a transparent
teleoperator the hand spring and the wall in series, (K_h·x_hd + K_e·x_w)/(K_h + K_e), for a
PD coupling wherever its springs balance. Over the last ``tail_s`` seconds of the run:

* the amplitude of each ADC and DAC code, (max − min)/2, in LSB, and its code changes per s;
* the period: exact (in steps) when the I/O codes repeat exactly over the window, else the
  mean period of the busiest ADC code (the DAC code when no ADC code changes): the window
  over the number of its upward crossings of its mean;
* the rest error: mean ADC code minus x_eq/LSB_x per side, the larger of master and slave.

Verdict: ``settles`` (every code constant, rest error ≤ 1 LSB), ``dead band`` (constant codes
stuck more than 1 LSB from x_eq) or ``limit cycle`` (codes keep changing).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..engines.sim import Model, Run, RunResult, simulate
from ..fixedpoint.design import Design
from ..params import Params, Scenario
from .linear import ControllerSS
from .plant import OUTPUTS, closed_loop

OFFSET_LSB = 3.0  #: the hand's offset from rest [ADC LSB]
WALL_LSB = 20.0  #: wall position behind the rest point [ADC LSB]
DURATION_S = 2.0  #: run length [s]
TAIL_S = 1.0  #: analysed window at the end [s]


@dataclass(frozen=True)
class RestCase:
    """One run at rest: a design (or the float reference) in one environment."""

    design: str  #: a label, e.g. "design", "wl22", "float"
    case: str  #: the scenario whose hand and wall are used
    x_eq_lsb: tuple[float, float]  #: the linear equilibrium, master and slave [ADC LSB]
    amplitude_adc_lsb: tuple[float, float]
    amplitude_dac_lsb: tuple[float, float]
    adc_changes_per_s: float
    period_steps: float | None
    period_exact: bool
    rest_error_adc_lsb: float
    overflow_count: int
    Ts: float

    @property
    def verdict(self) -> str:
        if self.adc_changes_per_s == 0 and max(self.amplitude_dac_lsb) == 0:
            return "settles" if abs(self.rest_error_adc_lsb) <= 1.0 else "dead band"
        return "limit cycle"

    def to_json(self) -> dict[str, Any]:
        return {"design": self.design, "case": self.case, "verdict": self.verdict,
                "amplitude_adc_lsb": list(self.amplitude_adc_lsb),
                "amplitude_dac_lsb": list(self.amplitude_dac_lsb),
                "adc_changes_per_s": round(self.adc_changes_per_s, 3),
                "period_steps": None if self.period_steps is None
                else round(self.period_steps, 2),
                "period_s": None if self.period_steps is None
                else float(f"{self.period_steps * self.Ts:.6g}"),
                "period_exact": self.period_exact,
                "rest_error_adc_lsb": round(self.rest_error_adc_lsb, 3),
                "x_eq_adc_lsb": [round(x, 3) for x in self.x_eq_lsb],
                "overflow_count": self.overflow_count}


def rest_scenario(p: Params, sc: Scenario, offset_lsb: float = OFFSET_LSB,
                  wall_lsb: float = WALL_LSB, ctrl: ControllerSS | None = None
                  ) -> tuple[Scenario, tuple[float, float]]:
    """The rest run of ``sc``'s hand and wall (module doc) and its equilibrium [LSB]: that
    of the linear closed loop with ``ctrl`` (any controller), else the transparent one."""
    L = p.LSB_x
    x_hd = offset_lsb * L
    traj = ((0.005, x_hd), (DURATION_S - 0.005, None))
    wall = sc.x_w is not None
    x_w = -wall_lsb * L if wall else 0.0
    K_e, B_e = (sc.K_e, sc.B_e) if wall else (0.0, 0.0)
    rest = (Scenario(f"rest-{sc.name}", traj, K_h=sc.K_h, B_h=sc.B_h, x_w=x_w, K_e=sc.K_e,
                     B_e=sc.B_e) if wall else
            Scenario(f"rest-{sc.name}", traj, K_h=sc.K_h, B_h=sc.B_h))
    if ctrl is None:
        x_eq = (sc.K_h * x_hd + K_e * x_w) / (sc.K_h + K_e)
        return rest, (x_eq / L, x_eq / L)
    # X = A·X + B·F at rest: the hand target acts as F_h = K_h·x_hd, the wall's offset
    # as F_e = −K_e·x_w (the loop's own springs are K_h·x_m and K_e·x_s)
    cl = closed_loop(p, ctrl, sc.K_h, sc.B_h, K_e, B_e)
    F = np.array([sc.K_h * x_hd, -K_e * x_w])
    X = np.linalg.solve(np.eye(cl.A.shape[-1]) - cl.A, cl.B @ F)
    Y = cl.C @ X + cl.D @ F
    return rest, (float(Y[OUTPUTS.index("x_m")] / L), float(Y[OUTPUTS.index("x_s")] / L))


def exact_period(X: np.ndarray, max_period: int | None = None) -> int | None:
    """The smallest p with X[k+p] = X[k] over the whole window (p ≤ len/3, or
    ``max_period``), else None. X: (n, ≤ 4) integer codes of at most 16 bits."""
    n = len(X)
    key = np.zeros(n, dtype=np.int64)
    for i in range(X.shape[1]):
        key |= (X[:, i].astype(np.int64) & 0xFFFF) << (16 * i)
    top = n // 3 if max_period is None else min(n // 3, max_period)
    cand = np.nonzero(key[1:top + 1] == key[0])[0] + 1
    for j in range(1, 64):  # cheap filter: the first 64 rows must repeat
        cand = cand[key[cand + j] == key[j]]
    for p in cand.tolist():
        if np.array_equal(key[p:], key[:-p]):
            return int(p)
    return None


def mean_period(y: np.ndarray) -> float | None:
    """The mean period [steps] of ``y``: the window over its upward crossings of its mean
    (None: fewer than one crossing)."""
    y = y.astype(np.float64) - y.mean()
    up = int(np.count_nonzero((y[:-1] < 0) & (y[1:] >= 0)))
    return len(y) / up if up else None


def measure(r: RunResult, label: str, x_eq_lsb: tuple[float, float], tail_s: float = TAIL_S
            ) -> RestCase:
    """The figures of one rest run (module doc)."""
    assert r.codes is not None and r.dac is not None
    Ts = r.run.params.controller.Ts
    n = int(round(tail_s / Ts))
    codes = r.codes[-n:].astype(np.int64)
    dac = r.dac[-n:].astype(np.int64)
    amp_adc = tuple(float((codes[:, i].max() - codes[:, i].min()) / 2) for i in range(2))
    amp_dac = tuple(float((dac[:, i].max() - dac[:, i].min()) / 2) for i in range(2))
    changes = int(np.count_nonzero(np.diff(codes, axis=0)))
    X = np.concatenate([codes, dac], axis=1)
    p = exact_period(X)
    exact = p is not None
    period: float | None = float(p) if p is not None and p > 1 else None
    if p is None:  # the busiest ADC code, else the busiest DAC code
        busy = codes if changes else dac
        period = mean_period(busy[:, int(np.argmax(np.count_nonzero(np.diff(busy, axis=0),
                                                                      axis=0)))])
    err = codes.mean(axis=0) - np.asarray(x_eq_lsb)
    return RestCase(label, r.name.removeprefix("rest-"), x_eq_lsb,
                    (amp_adc[0], amp_adc[1]), (amp_dac[0], amp_dac[1]),
                    changes / tail_s, period, exact and period is not None,
                    float(err[np.argmax(np.abs(err))]), r.overflow_total, Ts)


def rest_cases(p: Params, scenarios: Sequence[Scenario],
               models: Sequence[tuple[str, Model | Design]],
               ctrl: ControllerSS | None = None) -> list[RestCase]:
    """Every model at rest in every scenario's environment, one batch per engine; the rest
    errors against the linear equilibrium of ``ctrl`` (None: the transparent one)."""
    plan = [rest_scenario(p, sc, ctrl=ctrl) for sc in scenarios]
    runs = [Run(p, s, m) for _, m in models for s, _ in plan]
    res = simulate(runs, record=True)
    out = []
    for i, r in enumerate(res):
        label = models[i // len(plan)][0]
        out.append(measure(r, label, plan[i % len(plan)][1]))
    return out

"""The tolerance a fixed-point design is judged by, and the verdict on a design's runs.

One spec for the main job (and the word-length exploration): against the float reference on
every scenario, the closed-loop position difference (max |Δ ADC code|, ADC LSB), the open-loop
force difference (max |Δ DAC code| of the float controller fed the same ADC codes, DAC LSB) and
the overflows allowed (all scenarios together). Defaults 2 / 8 / 0; the ``[tolerance]`` table
of a config or ``--tolerance adc=2,dac=8,overflow=0`` change them.

A switching controller (a dead zone, a contact flag, a friction sign) flips a branch a period
apart in fixed and float point, and from there its codes differ by hundreds of LSB while it
tracks as well: the largest difference judges it unfairly. ``figures=0.1`` (``[tolerance]
figures = 0.1``) judges it by what it does instead: per scenario (and axis) the fixed-point
position error RMS, force error RMS (f_h − f_e over the run: in free motion what the operator
feels) and force error RMS in contact at most (1 + 0.1) times the float reference's plus one
ADC LSB (position) or one DAC LSB (force), and the overflows as before;
the largest differences are then reported, not judged.

``beyond=0.01`` (``[tolerance] beyond = 0.01``) keeps the LSB bounds but allows a share of the
steps beyond them: per scenario (and axis) at most 1 % of the steps with a closed-loop
position difference above ``adc`` and at most 1 % with an open-loop force difference (master or
slave) above ``dac`` — for a controller whose switching decisions flip a period apart now and
then, each flip a short burst of large differences, while between them fixed and float agree
to the LSB. Which to use: ``beyond`` when fixed and float should agree step by step except at
the switching instants (it still fails a design that is off everywhere: at 12 bits most steps
are beyond); ``figures`` when the closed-loop behaviour is what matters and the runs may
drift apart (stick-slip friction, chaotic contact) while tracking as well. Both may be given;
each adds its checks.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .errors import UserError
from .params import BEYOND_RULE, Tolerance

__all__ = ["Tolerance", "Verdict", "parse_tolerance", "judge", "largest_judged",
           "tolerance_spec"]


def parse_tolerance(spec: str, base: Tolerance) -> Tolerance:
    """``adc=2,dac=8,overflow=0`` (any subset, over ``base``); UserError naming the bad key."""
    out: dict[str, Any] = {}
    for part in spec.split(","):
        if not part.strip():
            continue
        key, sep, val = part.partition("=")
        key = key.strip()
        if not sep or key not in ("adc", "dac", "overflow", "figures", "beyond"):
            raise UserError(f"--tolerance: '{part.strip()}' is not adc=N, dac=N, overflow=N, "
                            "figures=SHARE or beyond=SHARE (e.g. --tolerance "
                            "adc=2,dac=8,overflow=0)")
        try:
            x = float(val)
        except ValueError:
            raise UserError(f"--tolerance: {key} = '{val.strip()}' is not a number") from None
        if not math.isfinite(x) or x < 0:
            raise UserError(f"--tolerance: {key} = {val.strip()} must be a finite number >= 0")
        if key == "beyond" and x >= 1:
            raise UserError(f"--tolerance: beyond = {val.strip()} is {BEYOND_RULE}")
        if key == "overflow":
            if x != int(x):
                raise UserError(f"--tolerance: overflow = {val.strip()} must be a whole "
                                "number of overflows")
            out[key] = int(x)
        else:
            out[key] = x
    if ("adc" in out or "dac" in out) and "figures" not in out and "beyond" not in out:
        # adc=/dac= alone ask for the largest differences to be judged
        out["figures"] = out["beyond"] = 0.0
    return dataclasses.replace(base, **out)


@dataclass(frozen=True)
class Verdict:
    """Whether a design meets a tolerance, and what fails."""

    tolerance: Tolerance
    failures: tuple[str, ...]
    worst: dict[str, float]  #: worst position/force difference and total overflows

    @property
    def ok(self) -> bool:
        return not self.failures

    def line(self) -> str:
        spec = tolerance_spec(self.tolerance)
        if self.ok:
            return (f"design meets the tolerance ({spec}): position {self.worst['adc']:g} ADC "
                    f"LSB, force {self.worst['dac']:g} DAC LSB, {self.worst['overflow']:g} "
                    "overflows")
        return f"design FAILS the tolerance ({spec}): " + "; ".join(self.failures)

    def to_json(self) -> dict[str, Any]:
        return {"ok": self.ok, "tolerance": dataclasses.asdict(self.tolerance),
                "worst": self.worst, "failures": list(self.failures)}


def tolerance_spec(t: Tolerance) -> str:
    """The tolerance in words, as the verdict line gives it."""
    parts = []
    if t.figures > 0:
        parts.append(f"figures within {100 * t.figures:g} % of the float reference's + 1 LSB")
    if t.beyond > 0:
        parts.append(f"at most {100 * t.beyond:g} % of steps beyond adc={t.adc:g}, "
                     f"dac={t.dac:g}")
    if not parts:
        parts.append(f"adc={t.adc:g}, dac={t.dac:g}")
    return ", ".join(parts) + f", overflow={t.overflow}"


def largest_judged(t: Tolerance) -> bool:
    """Whether the tolerance judges the largest differences (neither figures nor beyond)."""
    return t.figures <= 0 and t.beyond <= 0


#: the closed-loop figures a ``figures`` tolerance judges, and their LSB floor's index
FIGURES = (("pos_err_rms_um", "position error RMS", "um", 0),
           ("force_err_rms_mN", "force error RMS", "mN", 1),
           ("force_err_contact_rms_mN", "force error RMS in contact", "mN", 1))


def judge(tol: Tolerance, scenarios: Mapping[str, Mapping[str, Any]],
          reference: Mapping[str, Mapping[str, Any]] | None = None,
          lsb: tuple[float, float] = (0.0, 0.0)) -> Verdict:
    """The verdict on per-scenario fixed-point metrics (``metrics_fixed.json``'s scenarios:
    ``pos_diff_max_lsb``, ``fm_diff_max_lsb``, ``fs_diff_max_lsb``, ``overflow_count``,
    ``adc_saturated_steps``; with ``figures``, ``pos_err_rms_um``, ``force_err_rms_mN`` and
    ``force_err_contact_rms_mN`` against ``reference``, the float runs' metrics of the same
    keys, and ``lsb``: one ADC LSB [um] and one DAC LSB [mN]; with ``beyond``,
    ``pos_beyond_steps`` and ``force_beyond_steps`` of ``steps``). A scenario whose positions
    leave the ADC range fails: its controller saw clipped codes, so its figures judge
    nothing."""
    if tol.figures > 0 and reference is None:
        raise ValueError("a figures tolerance needs the float reference's metrics")
    fails = []
    worst_adc = worst_dac = 0.0
    total = clipped = 0
    for name, m in scenarios.items():
        pos = float(m["pos_diff_max_lsb"])
        force = float(max(m["fm_diff_max_lsb"], m["fs_diff_max_lsb"]))
        worst_adc, worst_dac = max(worst_adc, pos), max(worst_dac, force)
        total += int(m["overflow_count"])
        sat = int(m.get("adc_saturated_steps", 0))
        clipped += sat
        if sat:
            fails.append(f"{name}: ADC saturated in {sat} steps (a position outside the ADC "
                         "range)")
        if tol.figures > 0:
            assert reference is not None
            for key, what, unit, k in FIGURES:
                got, ref = float(m[key]), float(reference[name][key])
                bound = (1 + tol.figures) * ref + lsb[k]
                if got > bound:
                    fails.append(f"{name}: {what} {got:.4g} {unit} > {bound:.4g} (float "
                                 f"{ref:.4g} {unit} + {100 * tol.figures:g} % + 1 LSB)")
        if tol.beyond > 0:
            n = max(1, int(m["steps"]))
            for key, what, bound, unit in (("pos_beyond_steps", "position", tol.adc, "ADC"),
                                           ("force_beyond_steps", "force", tol.dac, "DAC")):
                share = int(m[key]) / n
                if share > tol.beyond:
                    fails.append(f"{name}: {what} beyond {bound:g} {unit} LSB in "
                                 f"{100 * share:.3g} % of steps > {100 * tol.beyond:g} %")
        if not largest_judged(tol):
            continue
        if pos > tol.adc:
            fails.append(f"{name}: position {pos:g} ADC LSB > {tol.adc:g}")
        if force > tol.dac:
            fails.append(f"{name}: force {force:g} DAC LSB > {tol.dac:g}")
    if total > tol.overflow:
        fails.append(f"{total} overflows > {tol.overflow}")
    return Verdict(tol, tuple(fails), {"adc": worst_adc, "dac": worst_dac,
                                       "overflow": float(total),
                                       "adc_saturated_steps": float(clipped)})

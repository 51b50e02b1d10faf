"""The parameter reference of docs/reference.md, generated from the dataclasses of
:mod:`fxp_bilateral.params` so that it cannot drift: every field's config key, Python name,
default, unit and meaning (its ``#:`` comment in params.py, the unit in its last ``[…]``) and
the paper's symbol. ``python -m fxp_bilateral.paramdoc --write`` rewrites the section between
the markers; a test checks that the file holds what this module makes."""

from __future__ import annotations

import dataclasses
import inspect
import io
import re
import sys
import tokenize
from pathlib import Path

from . import params
from .params import (
    Arm,
    Axes,
    Controller,
    FourChannel,
    FrictionComp,
    Hardware,
    Params,
    Plant,
    Scenario,
    Sensors,
    Tolerance,
)

BEGIN = ("<!-- params:begin (generated from fxp_bilateral/params.py by "
         "`python -m fxp_bilateral.paramdoc --write`; do not edit) -->")
END = "<!-- params:end -->"

#: (config table, Python name of the object in a build(p) function, class)
TABLES: tuple[tuple[str, str, type], ...] = (
    ("[plant]", "p.plant", Plant),
    ("[controller]", "p.controller", Controller),
    ("[4ch]", "p.four_channel", FourChannel),
    ("[smc_fc]", "p.friction_comp", FrictionComp),
    ("[sensors]", "p.sensors", Sensors),
    ("[hardware]", "p.hardware", Hardware),
    ("[tolerance]", "p.tolerance", Tolerance),
    ("[axes]", "p.axes", Axes),
    ("[arm]", "p.axes.arm", Arm),
    ("[scenarios.NAME]", "p.scenario(NAME)", Scenario),
)

#: fields a config does not spell as keys (the per-axis lists, parsed from other keys)
INTERNAL = {(Scenario, "per_axis"), (Axes, "plant_lists"), (Axes, "controller_lists"),
            (Axes, "smc_fc_lists"), (Axes, "arm")}

#: the paper's symbol of each field ("—": a choice of this tool, not in the paper)
SYMBOL: dict[tuple[type, str], str] = {
    (Plant, "m_m"): "m_m (Table 1)", (Plant, "m_s"): "m_s (Table 1)",
    (Plant, "f_max"): "f_max (Table 1)", (Plant, "f_coulomb"): "—",
    (FrictionComp, "F_c"): "F̂_c", (FrictionComp, "v_dead"): "—", (FrictionComp, "v_ramp"): "—",
    (FrictionComp, "f_on"): "—", (FrictionComp, "f_off"): "—", (FrictionComp, "b_max"): "—",
    (FrictionComp, "f_top"): "—",
    (Controller, "D"): "D (eqs. 50–51)", (Controller, "k_p"): "k_p (eq. 35)",
    (Controller, "k_v"): "k_v (eq. 35)", (Controller, "M_c"): "M_c (eq. 36)",
    (Controller, "g"): "g (eq. 54)", (Controller, "omega_v"): "ω_v (Table 1)",
    (Controller, "Ts"): "T_s", (Controller, "m_m_nom"): "m̂_m", (Controller, "m_s_nom"): "m̂_s",
    (Controller, "delay_steps"): "—", (Controller, "name"): "—",
    (FourChannel, "Kp_m"): "C_m^p = Kp_m + Kv_m·s (eq. 19)", (FourChannel, "Kv_m"): "C_m^p",
    (FourChannel, "Kp_s"): "C_s^p (eq. 19)", (FourChannel, "Kv_s"): "C_s^p",
    (FourChannel, "Cf_m"): "C_m^f (eqs. 19, 21)", (FourChannel, "Cf_s"): "C_s^f (eqs. 19, 21)",
    (Sensors, "adc_bits"): "—", (Sensors, "adc_range"): "—", (Sensors, "dac_bits"): "—",
    (Hardware, "clock_hz"): "—", (Hardware, "max_levels"): "—", (Hardware, "dsp"): "—",
    (Hardware, "const_mult"): "—",
    (Tolerance, "adc"): "—", (Tolerance, "dac"): "—", (Tolerance, "overflow"): "—",
    (Tolerance, "figures"): "—", (Tolerance, "beyond"): "—",
    (Scenario, "trajectory"): "x_hd(t) (Fig. 7)",
    (Scenario, "K_h"): "K_h (eq. 10)", (Scenario, "B_h"): "B_h (eq. 10)",
    (Scenario, "x_w"): "x_w (eq. 11)", (Scenario, "K_e"): "K_e (eq. 11)",
    (Scenario, "B_e"): "B_e (eq. 11)", (Scenario, "noise_lsb"): "—",
    (Scenario, "seed"): "—", (Axes, "n"): "—", (Axes, "plant"): "—",
    (Arm, "l1"): "—", (Arm, "l2"): "—", (Arm, "m1"): "—", (Arm, "m2"): "—",
    (Arm, "q1"): "—", (Arm, "q2"): "—",
}
#: derived quantities a build function reads: Params properties and their symbols
DERIVED_SYMBOL = {"m_m_nom": "m̂_m", "m_s_nom": "m̂_s", "LSB_x": "LSB_x (Table 1)",
                  "LSB_f": "LSB_f (Table 1)", "scenario_names": "—"}


def field_comments(cls: type) -> dict[str, str]:
    """The ``#:`` comment of every field of ``cls`` (on its line, or the lines above)."""
    src, first = inspect.getsourcelines(cls)
    text = "".join(src)
    comments: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT and tok.string.startswith("#:"):
            comments[tok.start[0]] = tok.string[2:].strip()
    out: dict[str, str] = {}
    lines = text.splitlines()
    for f in dataclasses.fields(cls):
        row = next(i for i, ln in enumerate(lines, 1)
                   if re.match(rf"\s+{re.escape(f.name)}\s*:", ln))
        if row in comments:
            out[f.name] = comments[row]
            continue
        above: list[str] = []
        k = row - 1
        while k in comments and lines[k - 1].lstrip().startswith("#:"):
            above.insert(0, comments[k])
            k -= 1
        if not above:
            raise ValueError(f"params.py: {cls.__name__}.{f.name} has no #: comment; add one "
                             "(it is the field's line in docs/reference.md)")
        out[f.name] = " ".join(above)
    return out


def unit_and_meaning(comment: str) -> tuple[str, str]:
    """The unit is the comment's last ``[…]``; the meaning the rest."""
    m = list(re.finditer(r" \[([^\]]+)\](?=$|[:;])", comment))
    if not m:
        return "—", comment
    last = m[-1]
    meaning = (comment[:last.start()].rstrip() + comment[last.end():]).strip()
    return last.group(1), meaning.rstrip(";:, ")


def _default(f: dataclasses.Field[object]) -> str:
    if f.default is dataclasses.MISSING:
        return "(required)"
    v = f.default
    return "None" if v is None else f"`{v!r}`"


def _cell(s: str) -> str:
    return s.replace("|", "\\|")


def section() -> str:
    """The generated markdown, markers included."""
    lines = [BEGIN, ""]
    for table, pyname, cls in TABLES:
        doc = " ".join((inspect.getdoc(cls) or "").split("\n\n")[0].split()).replace("``", "`")
        lines += [f"**`{table}`** — `{pyname}` ({cls.__name__}): {doc}", "",
                  "| key | default | unit | meaning | paper |", "|---|---|---|---|---|"]
        comments = field_comments(cls)
        for f in dataclasses.fields(cls):
            if (cls is Scenario and f.name == "name") or (cls, f.name) in INTERNAL:
                continue  # the table's NAME, not a key; or not a key at all
            unit, meaning = unit_and_meaning(comments[f.name])
            lines.append(f"| `{f.name}` | {_default(f)} | {_cell(unit)} | {_cell(meaning)} | "
                         f"{SYMBOL[(cls, f.name)]} |")
        if cls is Axes:
            lines += ["", "Per axis (n > 1): `[plant]` " + ", ".join(
                f"`{k}`" for k in params.PLANT_AXIS_KEYS) + " and every `[scenarios.NAME]` "
                "key take a number (every axis) or a list of n values (axis 0 first; `x_w` "
                "`\"none\"`: that axis has no wall); a trajectory point's target may be a list "
                "of n targets (the durations are shared). `p.axis(k)` is axis k's single-axis "
                "`Params`; `[controller] " + "`, `".join(params.CONTROLLER_AXIS_KEYS)
                + "` and `[smc_fc] " + "`, `".join(params.SMC_FC_AXIS_KEYS)
                + "` may be lists too (the controller's model of each axis). The controller "
                "is one graph on every axis: a constant that a per-axis value changes (a mass "
                "its model follows, a friction it compensates) is a per-axis constant (a small "
                "ROM indexed by the axis in the HDL, an array in C and HLS C++); a per-axis "
                "value that would change more (an operation, a table's entries) is refused.",
                ""]
        elif cls is Scenario:
            lines += ["`p.scenario(NAME).name` is the table's NAME (`all` is reserved); the "
                      "built-in scenarios are replaced by a table of the same name.", ""]
        else:
            lines.append("")
    lines += ["**Derived** (properties of `p`, read-only):", "",
              "| name | unit | meaning | paper |", "|---|---|---|---|"]
    for name, v in vars(Params).items():
        if isinstance(v, property):
            doc = inspect.getdoc(v) or ""
            unit, meaning = unit_and_meaning(doc.splitlines()[0] if doc else "")
            lines.append(f"| `p.{name}` | {_cell(unit)} | {_cell(meaning)} | "
                         f"{DERIVED_SYMBOL[name]} |")
    lines += ["", "Built-in scenarios (`p.scenarios`, the experiments of Fig. 7): " + "; ".join(
        f"`{s.name}` (" + ("no wall" if s.x_w is None else
                           f"x_w = {s.x_w:g} m, K_e = {s.K_e:g} N/m, B_e = {s.B_e:g} N·s/m")
        + f", {s.duration:g} s)" for s in params.DEFAULT_SCENARIOS) + ".", "", END]
    return "\n".join(lines)


def replaced(doc: str) -> str:
    """``doc`` with its generated section replaced by :func:`section`."""
    i, j = doc.index(BEGIN.split(" (")[0]), doc.index(END) + len(END)
    return doc[:i] + section() + doc[j:]


def main(argv: list[str]) -> int:
    ref = Path(__file__).resolve().parents[1] / "docs" / "reference.md"
    text = ref.read_text(encoding="utf-8")
    new = replaced(text)
    if "--write" in argv:
        ref.write_text(new, encoding="utf-8")
        return 0
    sys.stdout.write(section() + "\n")
    return 0 if new == text else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

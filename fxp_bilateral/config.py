"""TOML configuration: parse, validate, merge with the built-in defaults, write.

A user file overrides the built-in values key by key; its ``[scenarios.NAME]`` tables are
added to the built-in scenarios (same name: the built-in one is replaced as a whole).
Unknown keys and invalid values are rejected with a one-line :class:`UserError` naming the
file, the key and the fix, before any work starts. This module only parses and writes; the
``[types]`` table is resolved against the controller by :mod:`fxp_bilateral.load`.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from .errors import UserError
from .params import (
    AXIS_PLANTS,
    BEYOND_RULE,
    CONST_MULT,
    CONTROLLER_AXIS_KEYS,
    DEFAULT_SCENARIOS,
    PLANT_AXIS_KEYS,
    SMC_FC_AXIS_KEYS,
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
    TrajPoint,
    four_channel_gains,
)

#: the [types] table, validated here for keys and shapes; interpreted by
#: fxp_bilateral.fixedpoint.design
TypesTable = dict[str, Any]


@dataclass(frozen=True)
class Config:
    """A validated configuration: the parameters and the raw ``[types]`` table."""

    params: Params = field(default_factory=Params)
    types: TypesTable = field(default_factory=dict)
    source: str = "<built-in default>"  #: file name (as the user gave it) for messages


_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")


def _number(src: str, key: str, v: Any, *, positive: bool = True, allow_zero: bool = False
            ) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise UserError(f"{src}: {key} = {v!r} is not a number; give a real number (SI units)")
    x = float(v)
    if not math.isfinite(x):
        raise UserError(f"{src}: {key} = {v!r} is not finite; give a finite number")
    if positive and not (x > 0 or (allow_zero and x == 0)):
        need = "≥ 0" if allow_zero else "> 0"
        raise UserError(f"{src}: {key} = {v!r} must be {need}")
    return x


def _integer(src: str, key: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise UserError(f"{src}: {key} = {v!r} is not an integer; give an integer in {lo}..{hi}")
    if not lo <= v <= hi:
        raise UserError(f"{src}: {key} = {v} is out of range; give an integer in {lo}..{hi}")
    return v


def _check_keys(src: str, table: str, got: dict[str, Any], allowed: list[str]) -> None:
    for k in got:
        if k not in allowed:
            raise UserError(
                f"{src}: unknown key '{k}' in [{table}]; valid keys: {', '.join(allowed)}")


def _section(src: str, name: str, data: dict[str, Any], cls: type, base: Any) -> Any:
    """Override the dataclass ``base`` key by key from ``data`` (validated)."""
    if not isinstance(data, dict):
        raise UserError(f"{src}: [{name}] must be a table")
    allowed = [f.name for f in fields(cls)]
    _check_keys(src, name, data, allowed)
    out: dict[str, Any] = {}
    for k, v in data.items():
        key = f"[{name}].{k}"
        if name == "controller" and k == "delay_steps":
            out[k] = _integer(src, key, v, 0, 1)
        elif name == "controller" and k == "name":
            if not isinstance(v, str) or not v.strip():
                raise UserError(f"{src}: {key} = {v!r} is not a controller; give \"smc\", "
                                "\"4ch\" or \"path/to/module.py:build\"")
            out[k] = v.strip()
        elif name == "4ch" and k.startswith("Cf_"):
            out[k] = _number(src, key, v, positive=False)
        elif name == "smc_fc" and k in ("F_c", "b_max"):
            out[k] = _number(src, key, v, allow_zero=True)
        elif name == "sensors" and k in ("adc_bits", "dac_bits"):
            out[k] = _integer(src, key, v, 2, 32)
        elif name == "hardware" and k == "max_levels":
            out[k] = _integer(src, key, v, 2, 64)
        elif name == "hardware" and k == "dsp":
            out[k] = _integer(src, key, v, 0, 1024)
        elif name == "hardware" and k == "const_mult":
            if v not in CONST_MULT:
                raise UserError(f"{src}: {key} = {v!r} is not a choice; give "
                                + ", ".join(f'"{c}"' for c in CONST_MULT))
            out[k] = v
        elif name == "tolerance" and k == "overflow":
            out[k] = _integer(src, key, v, 0, 2**62)
        elif name == "tolerance" and k == "beyond":
            out[k] = _number(src, key, v, allow_zero=True)
            if out[k] >= 1:
                raise UserError(f"{src}: {key} = {v!r} is {BEYOND_RULE}")
        elif name == "tolerance" or (name == "plant" and k == "f_coulomb"):
            out[k] = _number(src, key, v, allow_zero=True)
        else:
            out[k] = _number(src, key, v)
    return replace(base, **out)


_SCENARIO_KEYS = [f.name for f in fields(Scenario) if f.name not in ("name", "per_axis")]

#: the largest [axes] n
MAX_AXES = 64


def _axes(src: str, data: Any, arm: Any) -> Axes:
    if not isinstance(data, dict):
        raise UserError(f"{src}: [axes] must be a table; give [axes] with n = <axis pairs>")
    _check_keys(src, "axes", data, ["n", "plant"])
    plant = data.get("plant", "independent")
    if plant not in AXIS_PLANTS:
        raise UserError(f"{src}: [axes].plant = {plant!r} is not a choice; give "
                        + ", ".join(f'"{c}"' for c in AXIS_PLANTS))
    if plant == "planar2":
        n = _integer(src, "[axes].n", data.get("n", 2), 2, 2)
        return Axes(n=n, plant=plant, arm=_arm(src, arm))
    n = _integer(src, "[axes].n", data.get("n", 1), 1, MAX_AXES)
    if arm is not None:
        raise UserError(f"{src}: [arm] is the arm of [axes] plant = \"planar2\"; set that "
                        "plant or remove [arm]")
    return Axes(n=n, plant=plant)


def _arm(src: str, data: Any) -> Arm:
    """The ``[arm]`` table: lengths and masses > 0, angles any; a home pose at the elbow's
    singularity (|sin q2| < 0.1: the arm stretched or folded) is refused."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise UserError(f"{src}: [arm] must be a table")
    _check_keys(src, "arm", data, [f.name for f in fields(Arm)])
    out = {k: _number(src, f"[arm].{k}", v, positive=k not in ("q1", "q2"))
           for k, v in data.items()}
    arm = replace(Arm(), **out)
    if abs(math.sin(arm.q2)) < 0.1:
        raise UserError(f"{src}: [arm].q2 = {arm.q2:g} puts the home pose at the elbow's "
                        "singularity (|sin q2| < 0.1); bend the elbow, e.g. q2 = 1.5708")
    return arm


def _lists(src: str, table: str, data: dict[str, Any], keys: Sequence[str], n: int
           ) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """Split a table into its scalar values and the per-axis lists of ``keys`` (each of
    length ``n``; a one-axis config takes no lists)."""
    scalars, lists = dict(data), {}
    for k in keys:
        v = data.get(k)
        if not isinstance(v, list):
            continue
        key = f"[{table}].{k}"
        if n == 1:
            raise UserError(f"{src}: {key} is a list but [axes] n = 1; give one number, or "
                            "set [axes] n to the number of axes")
        if len(v) != n:
            raise UserError(f"{src}: {key} has {len(v)} values but [axes] n = {n}; give one "
                            f"number for every axis or a list of {n}")
        lists[k] = list(v)
        scalars[k] = v[0]
    return scalars, lists


def _target(src: str, key: str, v: Any) -> float | None:
    return None if v == "hold" else _number(src, key, v, positive=False)


def _trajectory(src: str, key: str, v: Any, n: int = 1) -> tuple[tuple[TrajPoint, ...], ...]:
    """One trajectory per axis (every axis the same one unless a target is a list)."""
    hint = 'give a list of [duration_s, target_m] pairs, target a number or "hold"'
    if n > 1:
        hint += f" (or a list of {n} of them, one per axis)"
    if not isinstance(v, list) or not v:
        raise UserError(f"{src}: {key} must be a non-empty list; {hint}")
    pts: list[list[TrajPoint]] = [[] for _ in range(n)]
    for i, p in enumerate(v):
        if not isinstance(p, list) or len(p) != 2:
            raise UserError(f"{src}: {key}[{i}] = {p!r} is not a pair; {hint}")
        d = _number(src, f"{key}[{i}] duration", p[0])
        if isinstance(p[1], list):
            if n == 1:
                raise UserError(f"{src}: {key}[{i}] has a list of targets but [axes] n = 1; "
                                "give one target, or set [axes] n to the number of axes")
            if len(p[1]) != n:
                raise UserError(f"{src}: {key}[{i}] has {len(p[1])} targets but [axes] n = "
                                f"{n}; give one target for every axis or a list of {n}")
            tgts = [_target(src, f"{key}[{i}] target {a}", t) for a, t in enumerate(p[1])]
        else:
            tgts = [_target(src, f"{key}[{i}] target", p[1])] * n
        for a in range(n):
            pts[a].append((d, tgts[a]))
    return tuple(tuple(t) for t in pts)


def _scenario(src: str, name: str, data: Any, n: int = 1) -> Scenario:
    table = f"scenarios.{name}"
    if not _NAME_RE.match(name):
        raise UserError(f"{src}: scenario name '{name}' is invalid; use letters, digits, _ and -")
    if name == "all":
        raise UserError(f"{src}: scenario name 'all' is reserved; choose another name")
    if not isinstance(data, dict):
        raise UserError(f"{src}: [{table}] must be a table")
    _check_keys(src, table, data, _SCENARIO_KEYS)
    if "trajectory" not in data:
        raise UserError(f"{src}: [{table}] has no trajectory; add trajectory = [[0.5, 0.01], ...]")
    trajs = _trajectory(src, f"[{table}].trajectory", data["trajectory"], n)
    scalars, lists = _lists(src, table, {k: v for k, v in data.items() if k != "trajectory"},
                            [k for k in _SCENARIO_KEYS if k != "trajectory"], n)

    def value(k: str, key: str, v: Any) -> Any:
        if k == "seed":
            return _integer(src, key, v, 0, 2**63 - 1)
        if k == "x_w":
            if n > 1 and v == "none":
                return None
            if n > 1 and not isinstance(v, (int, float)):
                raise UserError(f"{src}: {key} = {v!r} is not a number; give a wall position "
                                "[m] or \"none\" (no wall on that axis)")
            return _number(src, key, v, positive=False)
        if k == "K_h":
            return _number(src, key, v)
        return _number(src, key, v, allow_zero=True)  # B_h, K_e, B_e, noise_lsb

    kw: dict[str, Any] = {"name": name, "trajectory": trajs[0]}
    per_axis: list[tuple[str, tuple[Any, ...]]] = []
    if len(set(trajs)) > 1:
        per_axis.append(("trajectory", trajs))
    for k, vs in lists.items():
        vals = tuple(value(k, f"[{table}].{k}[{a}]", v) for a, v in enumerate(vs))
        kw[k] = vals[0]
        per_axis.append((k, vals))
    for k, v in scalars.items():
        if k not in lists:
            kw[k] = value(k, f"[{table}].{k}", v)
    sc = Scenario(**kw, per_axis=tuple(per_axis))
    for a in range(n):
        s = sc.axis(a)
        if s.x_w is not None and s.K_e <= 0:
            where = "" if n == 1 else f" on axis {a}"
            raise UserError(f"{src}: [{table}] has a wall (x_w){where} but K_e is not > 0; "
                            "set K_e")
    return sc


def parse_config(data: dict[str, Any], src: str = "<dict>",
                 controller: str | None = None) -> Config:
    """Validate a parsed TOML document and merge it onto the defaults; ``controller``
    (``--controller``) overrides its ``[controller] name``. Pure parsing: ``types`` is the
    document's own ``[types]`` table (checked for shape only); :mod:`fxp_bilateral.load`
    resolves it against the controller."""
    allowed = ["plant", "controller", "4ch", "smc_fc", "sensors", "hardware", "tolerance",
               "axes", "arm", "scenarios", "types"]
    for k in data:
        if k not in allowed:
            raise UserError(f"{src}: unknown table [{k}]; valid tables: {', '.join(allowed)}")
    p = Params()
    axes = _axes(src, data.get("axes", {}), data.get("arm"))
    plant_data = data.get("plant", {})
    plant_lists: dict[str, list[Any]] = {}
    if isinstance(plant_data, dict):
        plant_data, plant_lists = _lists(src, "plant", plant_data, PLANT_AXIS_KEYS, axes.n)
    if plant_lists:  # each entry checked, named by its index (axis 0's is the table's value)
        axes = replace(axes, plant_lists=tuple(
            (k, tuple(_number(src, f"[plant].{k}[{a}]", v, allow_zero=k == "f_coulomb")
                      for a, v in enumerate(vs)))
            for k, vs in plant_lists.items()))
    plant = _section(src, "plant", plant_data, Plant, p.plant)
    if axes.plant == "planar2" and (plant.f_coulomb != 0 or any(
            k == "f_coulomb" and any(vs) for k, vs in axes.plant_lists)):
        raise UserError(f"{src}: [plant].f_coulomb: the planar2 arm has no joint friction "
                        "model; set f_coulomb = 0 or use [axes] plant = \"independent\"")
    ctrl_data = data.get("controller", {})
    if isinstance(ctrl_data, dict):
        ctrl_data, ctrl_lists = _lists(src, "controller", ctrl_data, CONTROLLER_AXIS_KEYS,
                                       axes.n)
        if ctrl_lists:  # the controller's model of each axis: per-axis constants
            axes = replace(axes, controller_lists=tuple(
                (k, tuple(_number(src, f"[controller].{k}[{a}]", v) for a, v in enumerate(vs)))
                for k, vs in ctrl_lists.items()))
    ctrl = _section(src, "controller", ctrl_data, Controller, p.controller)
    if controller is not None:
        ctrl = replace(ctrl, name=controller)
    four = _section(src, "4ch", data.get("4ch", {}), FourChannel, p.four_channel)
    fc_data = data.get("smc_fc", {})
    if isinstance(fc_data, dict):
        fc_data, fc_lists = _lists(src, "smc_fc", fc_data, SMC_FC_AXIS_KEYS, axes.n)
        if fc_lists:
            axes = replace(axes, smc_fc_lists=tuple(
                (k, tuple(_number(src, f"[smc_fc].{k}[{a}]", v, allow_zero=True)
                          for a, v in enumerate(vs)))
                for k, vs in fc_lists.items()))
    fcomp = _section(src, "smc_fc", fc_data, FrictionComp, p.friction_comp)
    if not fcomp.f_off < fcomp.f_on:
        raise UserError(f"{src}: [smc_fc] f_off = {fcomp.f_off:g} must be below f_on = "
                        f"{fcomp.f_on:g} (the contact detector's hysteresis)")
    sens = _section(src, "sensors", data.get("sensors", {}), Sensors, p.sensors)
    hw = _section(src, "hardware", data.get("hardware", {}), Hardware, p.hardware)
    tol = _section(src, "tolerance", data.get("tolerance", {}), Tolerance, p.tolerance)
    if hw.clock_hz * ctrl.Ts < 1:
        raise UserError(f"{src}: [hardware].clock_hz = {hw.clock_hz:g} gives less than one "
                        "clock cycle per control period Ts; raise clock_hz or Ts")
    scen = {s.name: s for s in DEFAULT_SCENARIOS}
    user_sc = data.get("scenarios", {})
    if not isinstance(user_sc, dict):
        raise UserError(f"{src}: [scenarios] must be a table of [scenarios.NAME] tables")
    for name, sd in user_sc.items():
        scen[name] = _scenario(src, name, sd, axes.n)
    for s in scen.values():
        n = s.steps(ctrl.Ts)
        if n < 1:
            raise UserError(f"{src}: scenario '{s.name}' is shorter than one period Ts")
        if n > 50_000_000:
            raise UserError(f"{src}: scenario '{s.name}' has {n} steps (> 5e7); shorten it")
    types = data.get("types", {})
    if not isinstance(types, dict):
        raise UserError(f"{src}: [types] must be a table")
    params = Params(plant=plant, controller=ctrl, sensors=sens, scenarios=tuple(scen.values()),
                    hardware=hw, tolerance=tol, four_channel=four, friction_comp=fcomp,
                    axes=axes)
    return Config(params=params, types=types, source=src)


def read_config_file(path: str | Path) -> dict[str, Any]:
    """The TOML document at ``path`` (UserError naming the file when it cannot be read or
    parsed)."""
    p = Path(path)
    src = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{src}: config file not found; check the path") from None
    except (OSError, UnicodeDecodeError) as e:
        raise UserError(f"{src}: cannot read config file ({e.__class__.__name__})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserError(f"{src}: invalid TOML ({e}); fix the syntax") from None


# --------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------

def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    return k if re.match(r"^[A-Za-z0-9_-]+$", k) else _toml_value(k)


def module_path(ref: str) -> tuple[str, str, str] | None:
    """A controller name's module file, ``:`` and function (``path/to/module.py[:func]``),
    or None for a built-in controller."""
    path, sep, func = ref.partition(":") if not ref.endswith(".py") else (ref, "", "")
    return (path, sep, func) if path.endswith(".py") else None


def module_relative_to(cfg: Config, folder: Path) -> Config:
    """The configuration with its controller module (a ``path/to/module.py[:func]``, taken
    from the working directory as loaded) named relative to ``folder``: a config file written
    there reads it again from its own folder. A built-in controller is left as it is."""
    ref = cfg.params.controller.name
    mod = module_path(ref)
    if mod is None:
        return cfg
    path, sep, func = mod
    rel = os.path.relpath(Path(path).resolve(), Path(folder).resolve())
    p = cfg.params
    return replace(cfg, params=replace(p, controller=replace(p.controller,
                                                              name=rel + sep + func)))


def config_to_toml(cfg: Config, header: str = "", folder: Path | None = None) -> str:
    """The full configuration as TOML text (deterministic; comments give units); ``folder``:
    where the file goes (a controller module is then named relative to it)."""
    if folder is not None:
        cfg = module_relative_to(cfg, folder)
    p = cfg.params
    lines: list[str] = []
    if header:
        lines += [f"# {h}" if h else "#" for h in header.splitlines()] + [""]
    units = {"m_m": "kg", "m_s": "kg", "f_max": "N", "f_coulomb": "N (Coulomb friction)",
             "D": "1/s", "k_p": "1/s^2", "k_v": "1/s",
             "M_c": "kg", "g": "rad/s", "omega_v": "rad/s", "Ts": "s", "m_m_nom": "kg",
             "m_s_nom": "kg", "adc_range": "m (half range)", "x_w": "m", "K_h": "N/m",
             "B_h": "N*s/m", "K_e": "N/m", "B_e": "N*s/m", "noise_lsb": "LSB_x (sigma)",
             "clock_hz": "Hz", "max_levels": "logic levels per HDL pipeline stage",
             "dsp": "shared multiplier units of the HDL datapath (0: fully parallel)",
             "const_mult": "products by a constant: dsp, csd (shift-adds) or auto",
             "adc": "ADC LSB, closed-loop position vs float",
             "dac": "DAC LSB, open-loop force vs float",
             "overflow": "overflows allowed, all scenarios",
             "figures": "share: closed-loop figures within it of the float reference's",
             "beyond": "share of steps allowed beyond adc/dac",
             "name": "smc, 4ch, smc_fc or path/to/module.py:build",
             "Kp_m": "N/m", "Kp_s": "N/m", "Kv_m": "N*s/m", "Kv_s": "N*s/m",
             "F_c": "N", "v_dead": "m/s", "v_ramp": "m/s", "f_on": "N", "f_off": "N",
             "b_max": "N*s/m", "f_top": "N", "l1": "m", "l2": "m", "m1": "kg",
             "m2": "kg", "q1": "rad (home pose)", "q2": "rad (home pose, relative)"}

    def section(name: str, obj: Any, none: str = "the plant's value",
                derived: dict[str, float] | None = None,
                lists: tuple[tuple[str, tuple[Any, ...]], ...] = ()) -> None:
        lines.append(f"[{name}]")
        per = dict(lists)
        for f in fields(obj):
            v = getattr(obj, f.name)
            if name == "tolerance" and f.name in ("figures", "beyond") and v == 0:
                continue  # off: written only when used (a config's bytes and hash stay)
            if f.name in per:
                v = ["none" if x is None else x for x in per[f.name]]
            if v is None:
                now = "" if derived is None else f"{derived[f.name]:.6g}  "
                lines.append(f"# {f.name} = {now}(default: {none})")
                continue
            u = units.get(f.name)
            lines.append(f"{f.name} = {_toml_value(v)}" + (f"  # {u}" if u else ""))
        lines.append("")

    if p.axes != Axes():
        lines += ["[axes]", f"n = {p.axes.n}  # master-slave axis pairs",
                  f"plant = {_toml_value(p.axes.plant)}", ""]
    if p.axes.plant == "planar2":
        section("arm", p.axes.arm)
    section("plant", p.plant, lists=p.axes.plant_lists)
    section("controller", p.controller, lists=p.axes.controller_lists)
    section("4ch", p.four_channel, "derived from [controller], eq. 21",
            four_channel_gains(p))
    section("smc_fc", p.friction_comp, "the plant's f_coulomb",
            {"F_c": p.plant.f_coulomb}, lists=p.axes.smc_fc_lists)
    section("sensors", p.sensors)
    section("hardware", p.hardware)
    section("tolerance", p.tolerance)
    for s in p.scenarios:
        lines.append(f"[scenarios.{_toml_key(s.name)}]")
        per = dict(s.per_axis)
        for f in fields(s):
            if f.name in ("name", "trajectory", "per_axis"):
                continue
            v = getattr(s, f.name)
            if f.name in per:
                v = ["none" if x is None else x for x in per[f.name]]
            if v is None:
                lines.append(f"# {f.name} = (no wall)")
                continue
            u = units.get(f.name)
            lines.append(f"{f.name} = {_toml_value(v)}" + (f"  # {u}" if u else ""))
        trajs = per.get("trajectory", (s.trajectory,))

        def target(i: int, trajs: tuple[Any, ...] = trajs) -> str:
            ts = ["hold" if t[i][1] is None else t[i][1] for t in trajs]
            return _toml_value(ts[0] if len(set(ts)) == 1 else ts)
        traj = ", ".join(f"[{_toml_value(d)}, {target(i)}]"
                         for i, (d, _) in enumerate(s.trajectory))
        lines.append(f"trajectory = [{traj}]  # [duration_s, target_m or \"hold\"]")
        lines.append("")
    if cfg.types:
        lines += types_to_toml(cfg.types)
    return "\n".join(lines).rstrip("\n") + "\n"


def types_to_toml(types: TypesTable) -> list[str]:
    """The [types] table as TOML lines: [types.default], [types.groups], [types.nodes]."""
    lines: list[str] = []
    for sub in ("default", "groups", "nodes"):
        t = types.get(sub)
        if not t:
            continue
        lines.append(f"[types.{sub}]")
        for k, v in t.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        lines.append("")
    return lines


def config_hash(cfg: Config) -> str:
    """Short SHA-256 of the effective configuration (its TOML), named in generated files."""
    return hashlib.sha256(config_to_toml(cfg).encode()).hexdigest()[:16]

"""Parameters of the teleoperator, the controller, the sensors and the scenarios.

Defaults are the paper's Tables 1–2 and the three experiments of Fig. 7. Every value is
overridable from a TOML config (see :mod:`fxp_bilateral.config`); all values are SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

#: a trajectory point: (duration in s, target in m, or None for "hold the last point")
TrajPoint = tuple[float, float | None]


@dataclass(frozen=True)
class Plant:
    """Two linear motors (paper Table 1): shaft masses and the thrust limit."""

    m_m: float = 0.035  #: master shaft mass [kg]
    m_s: float = 0.035  #: slave shaft mass [kg]
    f_max: float = 3.6  #: thrust limit of each motor [N]; also the DAC full scale
    #: Coulomb friction of each motor's guide [N] (0: none, the paper's scenarios)
    f_coulomb: float = 0.0


@dataclass(frozen=True)
class Controller:
    """The controller's gains and model (paper Table 2)."""

    D: float = 250.0  #: robustness gain of the SMC (eqs. 50–51) [1/s]
    k_p: float = 12000.0  #: position gain of the differential mode (eq. 35) [1/s²]
    k_v: float = 200.0  #: velocity gain of the differential mode [1/s]
    M_c: float = 0.035  #: virtual mass of the common mode (eq. 36) [kg]
    g: float = 250.0  #: reaction-force observer cutoff (eq. 54) [rad/s]
    omega_v: float = 250.0  #: velocity filter cutoff [rad/s]
    Ts: float = 20e-6  #: control period (50 kHz) [s]
    m_m_nom: float | None = None  #: controller's model of m_m (None: the plant's) [kg]
    m_s_nom: float | None = None  #: controller's model of m_s (None: the plant's) [kg]
    delay_steps: int = 0  #: 0: forces act in the same period; 1: one period of delay
    #: which controller runs: a built-in one ("smc", the paper's sliding-mode controller;
    #: "4ch", its practical 4-channel architecture; "smc_fc", smc with friction
    #: compensation and a contact schedule) or a user's "path/to/module.py:build"
    name: str = "smc"


@dataclass(frozen=True)
class FourChannel:
    """Gains of the practical 4-channel controller (paper eqs. 16–21); ``None`` derives the
    gain from ``[controller]`` so that the differential mode has the sliding-mode
    controller's dynamics (k_p, k_v) and the common mode its virtual mass M_c:
    Kp_i = m_i·k_p/2, Kv_i = m_i·k_v/2, Cf_i = m_i/(2·M_c) − 1 (m_i: the model masses)."""

    Kp_m: float | None = None  #: master local position gain, C_m^p = Kp_m + Kv_m·s [N/m]
    Kv_m: float | None = None  #: master local velocity gain [N·s/m]
    Kp_s: float | None = None  #: slave local position gain, C_s^p [N/m]
    Kv_s: float | None = None  #: slave local velocity gain [N·s/m]
    Cf_m: float | None = None  #: master local force gain C_m^f (dimensionless)
    Cf_s: float | None = None  #: slave local force gain C_s^f (dimensionless)


@dataclass(frozen=True)
class FrictionComp:
    """The friction-compensated sliding-mode controller (``smc_fc``): the paper's controller
    plus a Coulomb friction compensation F_c·sign(v̂) on each motor, off in a dead zone of the
    filtered velocity and ramped in beyond it, and in contact (detected on the estimated
    environment force, with hysteresis) a common-mode damping scheduled by a table on it."""

    F_c: float | None = None  #: compensated Coulomb force per motor [N] (None: f_coulomb)
    v_dead: float = 1e-3  #: no compensation while |v̂| < v_dead [m/s]
    v_ramp: float = 5e-4  #: beyond the dead zone it ramps to F_c over v_ramp [m/s]
    f_on: float = 0.05  #: contact detected when f̂_e rises above f_on [N]
    f_off: float = 0.02  #: contact released when f̂_e falls to f_off [N] (hysteresis)
    b_max: float = 1.0  #: common-mode damping in contact at f̂_e ≥ f_top [N·s/m]
    f_top: float = 2.0  #: the damping schedule's range 0 … f_top [N]


@dataclass(frozen=True)
class Sensors:
    """ADC (positions) and DAC (force commands), 16-bit two's complement by default."""

    adc_bits: int = 16  #: bits of each position ADC code (signed two's complement)
    adc_range: float = 0.025  #: half range of the position ADC [m]: codes span ±adc_range
    dac_bits: int = 16  #: bits of each force DAC code (signed); the DAC spans ±f_max


#: the ``[axes] plant`` choices: "independent" — n uncoupled master–slave axis pairs (a
#: Cartesian device); "planar2" — a 2-DoF planar master arm and slave arm (n = 2 joints,
#: :class:`Arm`)
AXIS_PLANTS = ("independent", "planar2")

#: the ``[plant]`` keys a config may give per axis (a list of n values)
PLANT_AXIS_KEYS = ("m_m", "m_s", "f_coulomb")
#: the ``[controller]`` keys a config may give per axis (the controller's model of each axis:
#: per-axis constants of the one datapath)
CONTROLLER_AXIS_KEYS = ("m_m_nom", "m_s_nom")
#: the ``[smc_fc]`` keys a config may give per axis
SMC_FC_AXIS_KEYS = ("F_c",)


@dataclass(frozen=True)
class Arm:
    """The 2-DoF planar arm of ``[axes] plant = "planar2"`` (``[arm]``): master and slave
    alike, horizontal (no gravity), two uniform links, a geared motor on each joint: the
    shoulder's on the base, the elbow's between link 1 and link 2 (its angle q2 relative to
    link 1, its torque reacting on link 1; its mass counted in link 1's). Defaults: a
    desktop device with 12 cm carbon-tube links.

    Each joint is one axis of the controller: its coordinate is the arc its link's tip
    travels from the home pose, x_k = l_k·(q_k − q_k0) [m], and its force the torque over
    the link length, f_k = τ_k/l_k [N], so a joint reads like a linear axis; ``[plant]
    m_m``/``m_s`` are the motors' rotor inertia through the gear, seen at the link tip
    (J_k·n_k²/l_k²) [kg], on the diagonal of M(q) only (the high-gear-ratio model: the
    rotor's own terms J_k and J_k·n_k, smaller by the ratio n_k, are left out). The
    hand and the wall act at the end effector: axis k's trajectory targets, hand and wall
    are along the k-th Cartesian axis (x, y), measured from the home end-effector point."""

    l1: float = 0.12  #: link 1 length (shoulder to elbow) [m]
    l2: float = 0.12  #: link 2 length (elbow to end effector) [m]
    m1: float = 0.03  #: link 1 mass (uniform) [kg]
    m2: float = 0.02  #: link 2 mass (uniform, the handle included) [kg]
    q1: float = 0.0  #: home pose: shoulder angle from the x axis [rad]
    q2: float = round(math.pi / 2, 12)  #: home pose: elbow angle, relative to link 1 [rad]


@dataclass(frozen=True)
class Axes:
    """The degrees of freedom: n master–slave axis pairs, one controller graph per axis (the
    same graph, constants and fixed-point types on every axis: one datapath)."""

    n: int = 1  #: master–slave axis pairs (1: the paper's single pair)
    #: how the axes are coupled: "independent" (n uncoupled axis pairs: a Cartesian device)
    plant: str = "independent"
    #: per-axis ``[plant]`` values given as lists: (key, (axis 0, …, axis n−1)) pairs
    plant_lists: tuple[tuple[str, tuple[float, ...]], ...] = ()
    #: per-axis ``[controller]`` values given as lists: (key, (axis 0, …, axis n−1)) pairs
    controller_lists: tuple[tuple[str, tuple[float, ...]], ...] = ()
    smc_fc_lists: tuple[tuple[str, tuple[float, ...]], ...] = ()  #: and ``[smc_fc]``'s
    arm: Arm = field(default_factory=Arm)  #: the arm of ``plant = "planar2"``


#: the ``[hardware] const_mult`` choices: how the HDL computes a product by a constant
CONST_MULT = ("dsp", "csd", "auto")


@dataclass(frozen=True)
class Hardware:
    """The FPGA the HDL targets run on (NI PXI-7841R: Virtex-5 LX30, 40 MHz top-level clock)."""

    clock_hz: float = 40e6  #: clock of the loop that holds the controller [Hz]
    max_levels: int = 6  #: logic levels chained in one pipeline stage of the HDL datapath
    dsp: int = 0  #: multiplier units of the resource-shared HDL datapath (0: fully parallel)
    #: products by a constant in the HDL: "dsp" (multipliers), "csd" (shift-adds of the
    #: constant's canonical signed digits) or "auto" (shift-adds where they save a DSP48E)
    const_mult: str = "dsp"


#: what ``[tolerance] beyond`` and ``--tolerance beyond=`` must be (one rule, two readers)
BEYOND_RULE = "a share of the steps: give a number below 1 (e.g. 0.01 for 1 %)"


@dataclass(frozen=True)
class Tolerance:
    """What a fixed-point design must meet against the float reference, on every scenario."""

    adc: float = 2.0  #: closed-loop position difference, max |Δ ADC code| [ADC LSB]
    dac: float = 8.0  #: open-loop force difference, max |Δ DAC code| [DAC LSB]
    overflow: int = 0  #: overflows allowed, all scenarios together [(node, step) count]
    #: > 0: judge a switching controller by its closed-loop figures instead of the largest
    #: differences: per scenario the position error RMS and the force error RMS in contact
    #: within this share of the float reference's, plus one ADC / DAC LSB (0: off)
    figures: float = 0.0
    #: > 0: judge by the share of steps beyond the bounds instead of the largest
    #: differences: per scenario at most this share of the steps with a position difference
    #: above ``adc``, and at most this share with a force difference above ``dac`` (0: off)
    beyond: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """One experiment: operator hand, environment, sensor noise and hand trajectory."""

    name: str  #: the scenario's name ([scenarios.NAME]; "all" is reserved)
    #: the hand's target: (duration [s], position [m] or None: hold; "hold" in TOML)
    #: points, joined by minimum-jerk segments from rest at 0
    trajectory: tuple[TrajPoint, ...]
    K_h: float = 300.0  #: hand stiffness [N/m]
    B_h: float = 4.0  #: hand damping [N·s/m]
    x_w: float | None = None  #: wall position [m]; None: free motion
    K_e: float = 0.0  #: wall stiffness [N/m]
    B_e: float = 0.0  #: wall damping [N·s/m]
    noise_lsb: float = 0.0  #: Gaussian position noise σ [LSB_x]
    seed: int = 0  #: seed of numpy's Generator(PCG64(seed)) for the noise
    #: per-axis values of the keys a config gives as lists (``[axes] n`` > 1): pairs
    #: (key, (value of axis 0, …, value of axis n−1)); "trajectory" holds one trajectory per
    #: axis. Empty: every axis runs the values above.
    per_axis: tuple[tuple[str, tuple[Any, ...]], ...] = ()

    def axis(self, k: int) -> Scenario:
        """The scenario as axis ``k`` (0-based) sees it: its per-axis values in place."""
        if not self.per_axis:
            return self
        return replace(self, per_axis=(), **{key: vals[k] for key, vals in self.per_axis})

    @property
    def duration(self) -> float:
        """Simulated time [s]: the sum of the trajectory's durations."""
        return math.fsum(d for d, _ in self.trajectory)

    def steps(self, Ts: float) -> int:
        """Number of control periods: round(T/Ts)."""
        return int(round(self.duration / Ts))


def _mm(points: list[tuple[float, float | None]]) -> tuple[TrajPoint, ...]:
    return tuple((d, None if x is None else round(x * 1e-3, 12)) for d, x in points)


#: the three experiments of Fig. 7, targets given in mm
DEFAULT_SCENARIOS: tuple[Scenario, ...] = (
    Scenario(
        name="free",
        trajectory=_mm([(0.1, None), (0.45, 10.0), (0.6, -10.0), (0.6, 10.0), (0.45, 0.0),
                        (0.3, None)]),
    ),
    Scenario(
        name="soft",
        x_w=5e-3, K_e=300.0, B_e=1.0,
        trajectory=_mm([(0.1, None), (0.5, 13.0), (0.3, None), (0.4, 2.0), (0.5, 17.0),
                        (0.3, None), (0.5, 0.0), (0.2, None)]),
    ),
    Scenario(
        name="hard",
        x_w=5e-3, K_e=20000.0, B_e=10.0,
        trajectory=_mm([(0.1, None), (0.5, 9.2), (0.3, None), (0.4, 2.0), (0.5, 11.8),
                        (0.3, None), (0.5, 0.0), (0.2, None)]),
    ),
)


@dataclass(frozen=True)
class Params:
    """Everything a run needs except the fixed-point types."""

    plant: Plant = field(default_factory=Plant)
    controller: Controller = field(default_factory=Controller)
    sensors: Sensors = field(default_factory=Sensors)
    scenarios: tuple[Scenario, ...] = DEFAULT_SCENARIOS
    hardware: Hardware = field(default_factory=Hardware)
    tolerance: Tolerance = field(default_factory=Tolerance)
    four_channel: FourChannel = field(default_factory=FourChannel)
    friction_comp: FrictionComp = field(default_factory=FrictionComp)
    axes: Axes = field(default_factory=Axes)

    def axis(self, k: int) -> Params:
        """The single-axis parameters of axis ``k`` (0-based): its plant values and its
        scenarios' per-axis values in place, ``[axes] n`` = 1. Axis 0 of a one-axis config
        is the config itself."""
        if self.axes.n == 1:
            return self
        plant = replace(self.plant, **{key: vals[k] for key, vals in self.axes.plant_lists})
        per: dict[str, Any] = {key: vals[k] for key, vals in self.axes.controller_lists}
        ctrl = replace(self.controller, **per)
        per = {key: vals[k] for key, vals in self.axes.smc_fc_lists}
        fcomp = replace(self.friction_comp, **per)
        return replace(self, plant=plant, controller=ctrl, friction_comp=fcomp,
                       scenarios=tuple(s.axis(k) for s in self.scenarios), axes=Axes())

    # --- derived quantities -------------------------------------------------------------
    @property
    def m_m_nom(self) -> float:
        """The controller's model of the master mass [kg]: m_m_nom, else the plant's m_m."""
        c = self.controller
        return self.plant.m_m if c.m_m_nom is None else c.m_m_nom

    @property
    def m_s_nom(self) -> float:
        """The controller's model of the slave mass [kg]: m_s_nom, else the plant's m_s."""
        c = self.controller
        return self.plant.m_s if c.m_s_nom is None else c.m_s_nom

    @property
    def LSB_x(self) -> float:
        """Position ADC resolution [m]: 2·adc_range / 2^adc_bits (≈ 0.763 µm)."""
        return 2.0 * self.sensors.adc_range / 2.0 ** self.sensors.adc_bits

    @property
    def LSB_f(self) -> float:
        """Force DAC resolution [N]: 2·f_max / 2^dac_bits (≈ 0.11 mN)."""
        return 2.0 * self.plant.f_max / 2.0 ** self.sensors.dac_bits

    def scenario(self, name: str) -> Scenario:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise KeyError(name)

    @property
    def scenario_names(self) -> tuple[str, ...]:
        """The scenarios' names, in order."""
        return tuple(s.name for s in self.scenarios)


def four_channel_gains(p: Params) -> dict[str, float]:
    """Kp_i, Kv_i, Cf_i of the 4-channel controller: the ``[4ch]`` values, or derived from
    ``[controller]`` (:class:`FourChannel`): Kp_i = m_i·k_p/2, Kv_i = m_i·k_v/2,
    Cf_i = m_i/(2·M_c) − 1 with the model masses m_i."""
    c, f = p.controller, p.four_channel
    mass = {"m": p.m_m_nom, "s": p.m_s_nom}
    out: dict[str, float] = {}
    for i, m in mass.items():
        derived = {"Kp": m * c.k_p / 2.0, "Kv": m * c.k_v / 2.0, "Cf": m / (2.0 * c.M_c) - 1.0}
        for k, v in derived.items():
            given = getattr(f, f"{k}_{i}")
            out[f"{k}_{i}"] = v if given is None else float(given)
    return out

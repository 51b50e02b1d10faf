"""Closed-loop modes: eigenvalues of the sampled loop, their damping and frequency.

A discrete eigenvalue z maps to the continuous-time pole s = ln(z)/Ts: frequency |Im s|/2π,
damping ratio ζ = −Re s/|s|, time constant −1/Re s. The loop is stable when every |z| < 1;
the spectral radius max |z| is the stability margin (1 − ρ per period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Mode:
    """One closed-loop eigenvalue (for a complex pair: the one with Im z ≥ 0)."""

    z: complex
    Ts: float

    @property
    def s(self) -> complex:
        return complex(np.log(complex(self.z))) / self.Ts if self.z != 0 else complex(-math.inf)

    @property
    def magnitude(self) -> float:
        return abs(self.z)

    @property
    def freq_hz(self) -> float:
        return abs(self.s.imag) / (2 * math.pi) if self.z != 0 else 0.0

    @property
    def damping(self) -> float:
        """ζ = −Re s/|s| (1 for a real pole, < 0 for a growing mode)."""
        s = self.s
        return -s.real / abs(s) if self.z != 0 and abs(s) > 0 else 1.0

    @property
    def time_constant_s(self) -> float | None:
        """−1/Re s (None for z = 0 or a mode that does not decay)."""
        s = self.s
        return -1.0 / s.real if self.z != 0 and s.real < 0 else None

    def to_json(self) -> dict[str, Any]:
        s = self.s
        return {"z": [_r(self.z.real), _r(self.z.imag)], "abs": _r(self.magnitude),
                "s": [_r(s.real), _r(s.imag)] if self.z != 0 else None,
                "freq_hz": _r(self.freq_hz), "damping": _r(self.damping),
                "time_constant_s": _r(self.time_constant_s)}


def _r(x: float | None, digits: int = 10) -> float | None:
    return None if x is None else float(f"{x:.{digits}g}")


def spectral_radius(A: np.ndarray) -> np.ndarray:
    """max |eig(A)| over the last two axes (batched)."""
    return np.abs(np.linalg.eigvals(A)).max(axis=-1)


@dataclass(frozen=True)
class Spectrum:
    """The eigenvalues of one closed loop."""

    eigenvalues: np.ndarray
    Ts: float

    @classmethod
    def of(cls, A: np.ndarray, Ts: float) -> Spectrum:
        lam = np.linalg.eigvals(A)
        order = np.lexsort((lam.imag, -np.abs(lam)))  # largest |z| first
        return cls(lam[order], Ts)

    @property
    def radius(self) -> float:
        return float(np.abs(self.eigenvalues).max())

    @property
    def stable(self) -> bool:
        return self.radius < 1.0

    def modes(self) -> list[Mode]:
        """One mode per real eigenvalue and per complex pair (Im z ≥ 0 side)."""
        return [Mode(complex(z), self.Ts) for z in self.eigenvalues if z.imag >= 0]

    def slowest(self) -> Mode:
        """The mode with the largest |z| (the slowest decay)."""
        return max(self.modes(), key=lambda m: m.magnitude)

    def least_damped(self) -> Mode:
        """The oscillatory mode (Im z > 0) with the smallest damping ratio (else the slowest)."""
        osc = [m for m in self.modes() if m.z.imag > 1e-12]
        return min(osc, key=lambda m: m.damping) if osc else self.slowest()

    def to_json(self) -> dict[str, Any]:
        return {"spectral_radius": _r(self.radius), "stable": self.stable,
                "slowest": self.slowest().to_json(),
                "least_damped": self.least_damped().to_json(),
                "eigenvalues": [[_r(float(z.real)), _r(float(z.imag))]
                                for z in self.eigenvalues]}

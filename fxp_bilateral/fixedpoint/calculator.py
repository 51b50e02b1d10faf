"""`fxp-bilateral quantize VALUE --type T`: quantize one exact decimal value.

The value is parsed exactly (never through float), rounded to the type's fraction bits by the
rounding mode, fitted to its word length by the overflow mode, and reported as raw integer, hex
word, exact represented value, overflow flag and exact quantization error. Defaults are
LabVIEW's: round-half-even and saturate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .fxtype import (
    FxType,
    Overflow,
    Round,
    fraction_to_str,
    hex_word,
    parse_decimal,
    parse_type,
    quantize_fraction,
    to_decimal_str,
    to_fraction,
)

__all__ = ["QuantizeResult", "quantize_value"]

_OVERFLOW_WORD = {Overflow.SATURATE: "yes (saturated)", Overflow.WRAP: "yes (wrapped)"}


@dataclass(frozen=True)
class QuantizeResult:
    """One quantization: the input, its type and modes, and the exact result."""

    value_in: str
    type: FxType
    round: Round
    overflow_mode: Overflow
    raw: int
    hex: str  #: the raw word in hexadecimal, two's complement, WL bits wide (no 0x)
    value: str
    overflow: bool
    #: exact represented value − input, as an exact decimal ('p/q' if the input was a ratio)
    error: str

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict; the type in LabVIEW notation, values as exact decimal strings."""
        return {
            "value_in": self.value_in,
            "type": str(self.type),
            "ap_type": self.type.ap_type(self.round, self.overflow_mode),
            "round": self.round.value,
            "overflow_mode": self.overflow_mode.value,
            "raw": self.raw,
            "hex": f"0x{self.hex}",
            "value": self.value,
            "overflow": self.overflow,
            "error": self.error,
            "lsb": fraction_to_str(self.type.lsb),
        }

    def to_text(self) -> str:
        """A few aligned human-readable lines."""
        rows = [
            ("input", self.value_in),
            ("type", f"{self.type}  ({self.type.ap_type(self.round, self.overflow_mode)})"),
            ("modes", f"round {self.round.value}, overflow {self.overflow_mode.value}"),
            ("raw", str(self.raw)),
            ("hex", f"0x{self.hex}"),
            ("value", self.value),
            ("error", f"{self.error}  (value - input; LSB = {fraction_to_str(self.type.lsb)})"),
            ("overflow", _OVERFLOW_WORD[self.overflow_mode] if self.overflow else "no"),
        ]
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def quantize_value(
    value: str, type_str: str, rnd: str = "half-even", ovf: str = "saturate"
) -> QuantizeResult:
    """Quantize the decimal ``value`` to the type ``type_str``; UserError on bad input."""
    t = parse_type(type_str)
    rmode = Round.parse(rnd)
    omode = Overflow.parse(ovf)
    exact = parse_decimal(value)
    raw, overflowed = quantize_fraction(exact, t, rmode, omode)
    return QuantizeResult(
        value_in=value.strip(),
        type=t,
        round=rmode,
        overflow_mode=omode,
        raw=raw,
        hex=hex_word(raw, t),
        value=to_decimal_str(raw, t),
        overflow=overflowed,
        error=fraction_to_str(to_fraction(raw, t) - exact),
    )

"""The stress stimulus: seeded random and extreme ADC codes driving a controller in open
loop (the golden vectors' ``stress`` set, the optimiser's open-loop check)."""

from __future__ import annotations

import numpy as np

#: the stress set's length (at most 20 k steps)
STRESS_STEPS = 20_000
#: the stress codes' seed (axis k of a device of several axes: STRESS_SEED + k)
STRESS_SEED = 20240611


def stress_codes(n: int = STRESS_STEPS, seed: int = STRESS_SEED, bits: int = 16
                 ) -> np.ndarray:
    """Seeded random and extreme ADC codes: walks, full-scale steps, rail holds, jumps.

    The first tenth samples every kind of input in short segments (a simulator that runs
    only the first n/10 steps still sees the rails, the jumps and saturation), then each kind
    follows at length, then rest."""
    lo, hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    rng = np.random.Generator(np.random.PCG64(seed))

    def hold(a: int, b: int, m: int) -> np.ndarray:
        return np.tile(np.array([[a, b]]), (m, 1))

    def kinds(seg: int) -> list[np.ndarray]:
        jumps = np.empty((seg, 2), dtype=np.int64)
        jumps[0::2] = [lo, hi]
        jumps[1::2] = [hi, lo]
        every = max(1, seg // 40)
        return [
            np.cumsum(rng.integers(-3, 4, size=(seg, 2)), axis=0),  # small random walk
            hold(hi, hi, seg),  # hold at the top rail
            hold(lo, hi, seg // 2), hold(hi, lo, seg - seg // 2),  # opposite rails
            np.repeat(rng.choice([lo, hi, 0, lo // 2, hi // 2], size=(seg // every + 1, 2)),
                      every, axis=0)[:seg],  # full-scale steps
            jumps,  # ±full-scale jumps every period
            rng.integers(lo, hi + 1, size=(seg, 2)),  # uniform random codes
            hold(lo, lo, seg),  # hold at the bottom rail
            np.cumsum(rng.integers(-200, 201, size=(seg, 2)), axis=0),  # large random walk
        ]

    parts = kinds(n // 100) + kinds(n // 10)
    used = sum(len(p) for p in parts)
    parts.append(hold(0, 0, max(0, n - used)))  # back to rest
    codes = np.concatenate(parts)[:n]
    return np.clip(codes, lo, hi).astype(np.int32)

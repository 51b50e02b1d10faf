"""Design-space exploration: batch evaluation of fixed-point designs against the float
reference (evaluate), word-length sweeps (sweep) and per-node optimisation (optimize)."""

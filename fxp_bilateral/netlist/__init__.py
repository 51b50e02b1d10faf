"""The bit-true netlist (graph + design lowered once) and what reads it for hardware: the
DSP48E estimate and the HDL schedules."""

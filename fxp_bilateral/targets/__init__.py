"""The targets: one module per output language (C, HLS C++, Verilog, VHDL) and their templates.

Each target reads only the bit-true :class:`~fxp_bilateral.netlist.netlist.Netlist`: every
width, literal and shift comes from it, and Jinja2 templates in ``templates/`` only lay the
code out (widths and literals are computed in Python, never in a template). Each module also
says how its self-checking testbench is built and run with the real tools
(:class:`~fxp_bilateral.targets.base.Testbench`); :mod:`.verify` runs them on the golden
vectors (:mod:`.vectors`).
"""

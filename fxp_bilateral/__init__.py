"""fxp_bilateral: bit-exact fixed-point FPGA flow for a robust bilateral controller."""

__version__ = "0.1.0"

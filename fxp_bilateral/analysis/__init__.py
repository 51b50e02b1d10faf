"""Sampled-data analysis of the controller that will run (``fxp-bilateral analyze``).

The controller's discrete state-space model is read from the one dataflow graph
(:mod:`.linear`), closed with the plant discretized at Ts (:mod:`.plant`), and analysed for
stability (:mod:`.stability`, :mod:`.stiffness`), transparency and passivity (the hybrid matrix
of the paper's eqs. 12–15, :mod:`.twoport`), and for the quantization effects a linear model
cannot show (:mod:`.limit_cycle`). :mod:`.report` gathers them into one report.
"""

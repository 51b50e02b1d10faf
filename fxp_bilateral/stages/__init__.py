"""The stages of the pipeline as typed results: simulation, vectors and code, verification,
the hardware report, word-length exploration. The main job (:mod:`fxp_bilateral.flow`) runs
them; :mod:`fxp_bilateral.api` is the public face of them all."""

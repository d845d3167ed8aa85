"""Figures (:mod:`~linmpc.viz.plots`) and animations (:mod:`~linmpc.viz.animation`) of runs
(extra ``plot``: matplotlib)."""

"""The tracker's QP: its weights (:mod:`~linmpc.qp.weights`), index maps and fixed sparsity
pattern (:mod:`~linmpc.qp.layout`) and the condensed form (:mod:`~linmpc.qp.condensed`)."""

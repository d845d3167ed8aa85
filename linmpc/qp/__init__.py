"""The tracker's QP: its index maps and fixed sparsity pattern (:mod:`~linmpc.qp.layout`), each
step's values assembled into it (:mod:`~linmpc.qp.assemble`) and the condensed form
(:mod:`~linmpc.qp.condensed`); its weights are :mod:`linmpc.models.weights`."""

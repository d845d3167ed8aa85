"""The tracker's QP: index maps and the fixed sparsity pattern."""

from linmpc.qp.layout import QPWeights, SparseLayout

__all__ = ["QPWeights", "SparseLayout"]

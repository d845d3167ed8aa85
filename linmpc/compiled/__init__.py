"""The compiled twins of the step's numpy code, with numba (the ``fast`` extra): the registry that
compiles them and hands them out (:mod:`~linmpc.compiled.kernels`), and the loops, a module by
what they compute: :mod:`~linmpc.compiled.nearest`, :mod:`~linmpc.compiled.window`,
:mod:`~linmpc.compiled.cuts`, :mod:`~linmpc.compiled.regions`, :mod:`~linmpc.compiled.assembly`
and :mod:`~linmpc.compiled.progress`. The loops import only numpy."""

"""Many runs: the bench (:mod:`~linmpc.experiments.bench`), sweeps
(:mod:`~linmpc.experiments.sweep`), one task of either (:mod:`~linmpc.experiments.tasks`), where
they execute, in-process or on Dask (:mod:`~linmpc.experiments.executor`), and their tables
(:mod:`~linmpc.experiments.report`)."""

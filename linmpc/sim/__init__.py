"""Running a controller: the closed loop on the plant (:mod:`~linmpc.sim.loop`), the Navigator
that senses and replans (:mod:`~linmpc.sim.navigator`), the front door
(:mod:`~linmpc.sim.run`), a run's record and result (:mod:`~linmpc.sim.record`,
:mod:`~linmpc.sim.result`), its metrics (:mod:`~linmpc.sim.metrics`) and a run made elsewhere
scored alike (:mod:`~linmpc.sim.log`)."""

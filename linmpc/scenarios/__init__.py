"""Scenarios: the file format (:mod:`~linmpc.scenarios.files`, its tables' settings in
:mod:`~linmpc.scenarios.settings`, the scenario itself in :mod:`~linmpc.scenarios.scenario`), a
scenario from Python values (:mod:`~linmpc.scenarios.arguments`), where the robot may stand
(:mod:`~linmpc.scenarios.placement`), planning it (:mod:`~linmpc.scenarios.planning`), the
controllers it gives by name (:mod:`~linmpc.scenarios.factory`) and random ones
(:mod:`~linmpc.scenarios.generate`). The shipped suite lies in its ``suite`` folder once
installed."""

"""The controllers: the seam the closed loop reads (:mod:`~linmpc.control.controller`), what every
receding-horizon controller shares (:mod:`~linmpc.control.receding`), its settings
(:mod:`~linmpc.control.config`), the reference it reads each step (:mod:`~linmpc.control.guide`)
and the filter on the input it returns (:mod:`~linmpc.control.safety`); the LTV tracker
(:mod:`~linmpc.control.tracker`) and the paper's nonlinear MPC
(:mod:`~linmpc.control.nonlinear`)."""

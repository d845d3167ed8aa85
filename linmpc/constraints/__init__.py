"""The MPC's obstacle constraints, built on the obstacles' geometry (:mod:`linmpc.obstacles`): the
half-plane cuts and their rules (:mod:`~linmpc.constraints.cuts`), the convex free regions along
the path for the static obstacles (:mod:`~linmpc.constraints.regions`), the way round an obstacle
the path runs into (:mod:`~linmpc.constraints.detour`), and each step's rows in the cut slots
(:mod:`~linmpc.constraints.rows`)."""

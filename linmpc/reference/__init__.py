"""What the controllers track: a time-parameterised reference (:mod:`~linmpc.reference.timed`),
the reference that waits for the robot, by progress along the path
(:mod:`~linmpc.reference.progress`), the clock the time reference is read on
(:mod:`~linmpc.reference.clock`), and the polylines they share
(:mod:`~linmpc.reference.polyline`)."""

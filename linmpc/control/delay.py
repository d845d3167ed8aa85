"""A drive that applies each command some time after the state it was computed from
(:class:`Commands`): the commands sent and not yet in effect, the state they take the robot to,
and the input in effect at any moment (see :doc:`/concepts/robot`).

A real base takes 20-100 ms between the state a command was computed from and the moment its
wheels follow it: the measurement's age, the bus, the motor controller. A tracker that plans
from the measured state plans for a moment already past. With ``input_delay`` d, the command
computed at t takes effect at t + d, and the commands sent in the last d seconds govern the
robot until then: the tracker predicts the state at t + d from them, with the plant's motion,
and plans from there (production MPC path followers do the same).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from linmpc.models import Model

Array = NDArray[np.float64]


class Commands:
    """The commands a delayed drive has been sent, each taking effect ``delay`` seconds after
    it was sent (none in effect before the first: the robot at rest).

    Parameters
    ----------
    model : Model
        The robot's model (its ``plant_step`` moves the state).
    delay : float
        Seconds from a command's sending to its effect.
    """

    def __init__(self, model: Model, delay: float) -> None:
        self.model, self.delay = model, float(delay)
        self._sent: list[tuple[float, Array]] = []
        self._rest = np.zeros(model.nu)

    def reset(self) -> None:
        """Forget every command sent (a run starts over)."""
        self._sent.clear()

    def send(self, t: float, u: Array) -> None:
        """The command ``u`` sent at ``t``; the ones it makes unable to take effect again are
        dropped.

        Parameters
        ----------
        t : float
            Seconds.
        u : array (nu,)
            The command.
        """
        sent = self._sent
        while sent and sent[-1][0] >= t:  # a command sent again at the same time replaces it
            sent.pop()
        sent.append((float(t), np.array(u, dtype=float)))
        # The one in effect at t + delay and those after it are all that can matter.
        while len(sent) > 1 and sent[1][0] <= t - self.delay:
            sent.pop(0)

    def shift(self, seconds: float) -> None:
        """Move every command's time by ``seconds``: onto a new reference's clock.

        Parameters
        ----------
        seconds : float
            Added to each sending time.
        """
        self._sent = [(at + seconds, u) for at, u in self._sent]

    def in_effect(self, when: float) -> Array:
        """The command in effect at ``when``: the last one sent at least ``delay`` before.

        Parameters
        ----------
        when : float
            Seconds.
        """
        now = self._rest
        for sent_at, u in self._sent:
            if sent_at + self.delay > when + 1e-12:
                break
            now = u
        return now

    def ahead(self, s: Array, t: float, until: float) -> Array:
        """The state at ``until`` of a robot at ``s`` at ``t``, driven by the commands in effect
        between (each from its sending plus the delay).

        Parameters
        ----------
        s : array (nx,)
            The state at ``t``.
        t, until : float
            Seconds, ``until`` >= ``t``.
        """
        switches = [at + self.delay for at, _ in self._sent if t < at + self.delay < until]
        x = np.array(s, dtype=float)
        start = t
        for end in [*switches, until]:
            if end > start:
                x = self.model.plant_step(x, self.in_effect(start), end - start)
            start = end
        return np.asarray(x, dtype=float)

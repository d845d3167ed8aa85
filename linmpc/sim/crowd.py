"""People who react: a crowd of the extended social force model (Helbing and Molnar 1998;
Moussaid et al. 2010) through ``pysocialforce`` (the ``crowds`` extra), walking to their goals
round each other and, if they see it, round the robot (:class:`SocialCrowd`; see
:doc:`/concepts/people`)."""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc.errors import ConfigError, MissingDependency, install_line

Array = NDArray[np.float64]


class SocialCrowd:
    """People walking from ``starts`` to ``goals`` by the social force model, one control period
    at a time, given to a tracker as (n, 5) moving-disc rows (:meth:`rows`).

    Parameters
    ----------
    starts, goals : arrays (n, 2)
        Each person's start and goal, metres.
    speed : float
        The speed each sets out at, m/s (the model lets a person go 1.3 times faster).
    radius : float
        A person's radius for the tracker and the collision check, metres.
    dt : float
        The control period, seconds: one :meth:`step` is one period of the model.
    sees_robot : bool
        Whether people give way to the robot (it is one of the model's agents, moved to where
        the robot is at every step) or walk as if it were not there.

    Raises
    ------
    MissingDependency
        ``pysocialforce`` is not installed.
    ConfigError
        Starts and goals of other shapes, or sizes that are not positive finite numbers.
    """

    def __init__(
        self,
        starts: ArrayLike,
        goals: ArrayLike,
        *,
        speed: float = 1.2,
        radius: float = 0.3,
        dt: float = 0.1,
        sees_robot: bool = True,
    ) -> None:
        a, b = (np.asarray(v, dtype=float) for v in (starts, goals))
        if a.ndim != 2 or a.shape[1] != 2 or a.shape != b.shape or not len(a):
            raise ConfigError(
                f"starts and goals must be two (n, 2) arrays of one shape, got {a.shape} and "
                f"{b.shape}"
            )
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            raise ConfigError("starts and goals must be finite")
        for name, v in (("speed", speed), ("radius", radius), ("dt", dt)):
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a finite number > 0, got {v!r}")
        socialforce = _socialforce()
        heading = b - a
        norm = np.maximum(np.hypot(*heading.T), 1e-9)[:, None]
        state = np.hstack([a, speed * heading / norm, b])
        self.sees_robot, self.radius, self.dt = bool(sees_robot), float(radius), float(dt)
        if self.sees_robot:  # the robot, an agent whose state is the robot's at every step
            state = np.vstack([state, [0.0, 0.0, 1e-3, 0.0, 1e-3, 0.0]])
        self._sim = socialforce.Simulator(state)
        self._sim.peds.step_width = self.dt
        self._n = len(a)

    def __len__(self) -> int:
        return self._n

    def rows(self) -> Array:
        """The people as moving discs (x, y, r, vx, vy), (n, 5): metres and m/s, now."""
        s = self._sim.peds.state[: self._n]
        return np.column_stack([s[:, 0:2], np.full(self._n, self.radius), s[:, 2:4]])

    def step(self, robot: ArrayLike, velocity: ArrayLike = (0.0, 0.0)) -> Array:
        """Walk one control period, seeing the robot at ``robot`` (x, y) moving at ``velocity``
        (vx, vy) if they see it; the people's rows after it (:meth:`rows`).

        Parameters
        ----------
        robot : array (2,) or more
            The robot's position (a state's first two), metres.
        velocity : array (2,)
            Its velocity in the world, m/s.
        """
        peds = self._sim.peds
        if self.sees_robot:
            p, v = np.asarray(robot, dtype=float)[:2], np.asarray(velocity, dtype=float)[:2]
            peds.state[-1, 0:6] = [*p, *v, *(p + 10.0 * v)]
        self._sim.step()
        del peds.ped_states[:-1]  # (the model keeps every state it had; one is enough here)
        return self.rows()


@contextlib.contextmanager
def _quiet_import() -> Iterator[None]:
    """pysocialforce's import sets the root logger to DEBUG, adds a handler that prints every
    message, and opens ``file.log`` in the working folder: it is imported in a scratch folder,
    and the root logger is put back as it was."""
    root = logging.getLogger()
    level, handlers = root.level, list(root.handlers)
    disabled = logging.root.manager.disable
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as scratch:
        os.chdir(scratch)
        logging.disable(logging.CRITICAL)  # what its import logs (matplotlib's fonts, ...)
        try:
            yield
        finally:
            os.chdir(here)
            logging.disable(disabled)
            for h in list(root.handlers):
                if h not in handlers:
                    root.removeHandler(h)
                    h.close()
            root.setLevel(level)


def _socialforce() -> Any:
    """The ``pysocialforce`` module, imported quietly (:func:`_quiet_import`)."""
    try:
        with _quiet_import():
            import pysocialforce
    except ImportError as exc:
        raise MissingDependency(
            "a social force crowd needs pysocialforce: " + install_line("pysocialforce", "crowds")
        ) from exc
    return pysocialforce

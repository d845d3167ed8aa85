"""The robot-model seam: what the tracker, the NMPC, the simulation and the metrics ask of a
robot (see :doc:`/concepts/models`).

A model is a frozen dataclass whose fields are its physical parameters (they are also the keys a
scenario's ``[robot]`` table accepts for it). It declares its state and input names, its discrete
step and the sparsity of that step's Jacobians, its limits, and how a pose reference (the
planner's (x, y, theta) with (v, w)) becomes a reference in its own state and input.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import fields
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc.errors import ConfigError

if TYPE_CHECKING:
    from linmpc.models.weights import CostWeights, QPWeights

Array = NDArray[np.float64]
Pattern = tuple[tuple[int, int], ...]


def wrap_angle(angle: ArrayLike | float) -> Array:
    """Wrap angles in radians to [-pi, pi).

    Parameters
    ----------
    angle : float or array
        Angles in radians.
    """
    if isinstance(angle, float):  # one heading at every step: floats, the same operations
        return np.asarray((angle + math.pi) % (2.0 * math.pi) - math.pi)
    a = np.asarray(angle, dtype=float)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)


class Model(ABC):
    """A robot model for the MPC: its discrete step, its Jacobians' pattern and its limits.

    Subclasses are frozen dataclasses; their fields are physical parameters in SI units.

    Attributes
    ----------
    name : str
        The name a scenario's ``[robot] model`` gives.
    state_names, input_names : tuple of str
        Names of the state and input components, in order. The first three states are always
        the pose (x, y, theta) in metres and radians.
    a_pattern, b_pattern : tuple of (row, col)
        Structural non-zeros of the step's Jacobians d s+/d s and d s+/d u. Their order is the
        order of the value arrays :meth:`linearise` fills.
    linearise_loop : function or None
        :meth:`linearise` as a plain loop over the stages, in numba's subset of Python, called with
        the same arrays (C-ordered float64) and ``dt``: the tracker's compiled linearisation
        (:func:`linmpc.compiled.kernels.model_kernel`). It must give the same numbers as
        :meth:`linearise` to the last bit (``tests/test_kernels.py`` checks every model of
        :mod:`linmpc.models`). None, for a new model: the tracker calls :meth:`linearise`.
    """

    name: ClassVar[str]
    state_names: ClassVar[tuple[str, ...]]
    input_names: ClassVar[tuple[str, ...]]
    a_pattern: ClassVar[Pattern]
    b_pattern: ClassVar[Pattern]
    linearise_loop: ClassVar[Callable[..., None] | None] = None

    def _check_positive(self, *names: str, optional: bool = False) -> None:
        """Refuse a parameter that is not a finite number > 0 (or None when ``optional``)."""
        for name in names:
            v = getattr(self, name)
            if v is None and optional:
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"robot.{name} must be a finite number > 0, got {v!r}")
            if v <= 0:
                raise ConfigError(f"robot.{name} must be > 0, got {v!r}")

    @classmethod
    def parameters(cls) -> tuple[str, ...]:
        """The names of the model's parameters (its dataclass fields)."""
        return tuple(f.name for f in fields(cls))  # type: ignore[arg-type]

    @property
    def nx(self) -> int:
        """Number of state components."""
        return len(self.state_names)

    @property
    def nu(self) -> int:
        """Number of input components."""
        return len(self.input_names)

    # The model proper ------------------------------------------------------------------------
    @abstractmethod
    def step(self, state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
        """The discrete step the MPC predicts with (explicit Euler, as in the paper).

        Parameters
        ----------
        state : array (..., nx)
            States.
        control : array (..., nu)
            Inputs, held over the step.
        dt : float or array (...)
            Step in seconds.
        """

    @abstractmethod
    def plant_step(self, state: ArrayLike, control: ArrayLike, dt: ArrayLike) -> Array:
        """The motion of the real robot under an input held for ``dt`` (what the simulation
        integrates): exact, or accurate to well below a millimetre over a control step.

        Parameters
        ----------
        state : array (..., nx)
            States.
        control : array (..., nu)
            Inputs, held over the step.
        dt : float or array (...)
            Duration in seconds.
        """

    @abstractmethod
    def casadi_step(self, ca: Any, x: Any, u: Any, dt: float) -> Any:
        """The same step as :meth:`step`, as a CasADi expression (for the NMPC).

        Parameters
        ----------
        ca : module
            The ``casadi`` module.
        x, u : casadi.SX
            State (nx,) and input (nu,) symbols.
        dt : float
            Step in seconds.
        """

    @abstractmethod
    def jacobian_constants(self, dt: float) -> tuple[Array, Array]:
        """Values of the Jacobians' entries that do not depend on the linearisation point.

        Returns arrays in the order of :attr:`a_pattern` and :attr:`b_pattern`; the entries
        that :meth:`linearise` writes may hold anything.

        Parameters
        ----------
        dt : float
            Step in seconds.
        """

    @abstractmethod
    def linearise(
        self,
        states: Array,
        inputs: Array,
        dt: float,
        min_speed: Array,
        A: Array,
        B: Array,
        c: Array,
    ) -> None:
        """Linearise :meth:`step` around N points: ``s+ ~ A s + B u + c``, in place.

        Only the entries that vary are written into ``A`` and ``B``; the others keep the
        values of :meth:`jacobian_constants`.

        Parameters
        ----------
        states : array (N, nx)
            Linearisation states.
        inputs : array (N, nu)
            Linearisation inputs.
        dt : float
            Step in seconds.
        min_speed : array (N,)
            Floor on the forward speed inside the Jacobians, m/s: around v = 0 the heading has
            no effect on the position, and the linear model loses its steering.
        A : array (N, len(a_pattern))
            Values of d s+/d s, in the order of :attr:`a_pattern`.
        B : array (N, len(b_pattern))
            Values of d s+/d u, in the order of :attr:`b_pattern`.
        c : array (N, nx)
            The affine term.
        """

    # Limits ----------------------------------------------------------------------------------
    @abstractmethod
    def input_bounds(self, v_max: float, w_max: float) -> Array:
        """Symmetric bounds (nu,) on the inputs: ``|u_j| <= bound_j``.

        Parameters
        ----------
        v_max, w_max : float
            The robot's speed (m/s) and turn-rate (rad/s) limits.
        """

    def state_rows(self, v_max: float, w_max: float) -> tuple[Array, Array]:
        """Linear constraints ``|C s| <= h`` on every predicted state after the first.

        Returns ``C`` (nc, nx) and ``h`` (nc,); none by default.

        Parameters
        ----------
        v_max, w_max : float
            The robot's speed (m/s) and turn-rate (rad/s) limits.
        """
        return np.zeros((0, self.nx)), np.zeros(0)

    def rate_bounds(self, dt: float) -> Array | None:
        """Bounds (nu,) on the change of the input from one step to the next,
        ``|u_k - u_{k-1}| <= bound``, or None for no such limit.

        Parameters
        ----------
        dt : float
            Step in seconds.
        """
        return None

    def clip(
        self, state: Array, u: Array, u_prev: Array, dt: float, v_max: float, w_max: float
    ) -> Array:
        """The input to apply: ``u`` moved within every limit; a non-finite component is 0.

        Parameters
        ----------
        state : array (nx,)
            The measured state.
        u : array (nu,)
            The input the controller chose.
        u_prev : array (nu,)
            The input applied at the step before (for rate limits).
        dt : float
            Step in seconds.
        v_max, w_max : float
            The robot's speed and turn-rate limits.
        """
        hi = self.input_bounds(v_max, w_max)
        out = np.where(np.isfinite(u), u, 0.0)
        rate = self.rate_bounds(dt)
        # np.minimum of np.maximum is np.clip's own definition, without its wrapper (about a
        # microsecond a call on these few numbers, three calls a step).
        if rate is not None:
            out = np.minimum(np.maximum(out, u_prev - rate), u_prev + rate)
        return np.asarray(np.minimum(np.maximum(out, -hi), hi), dtype=float)

    def brake(self, state: Array, dt: float) -> Array:
        """The input that stops the robot as fast as its limits allow (before :meth:`clip`).

        Parameters
        ----------
        state : array (nx,)
            The measured state.
        dt : float
            Step in seconds.
        """
        return np.zeros(self.nu)

    def violation(
        self, states: Array, inputs: Array, dt: float, v_max: float, w_max: float
    ) -> float:
        """By how much a run exceeds the model's own limits beyond v_max and w_max (0 if not).

        Parameters
        ----------
        states : array (K + 1, nx)
            The run's states.
        inputs : array (K, nu)
            The applied inputs.
        dt : float
            Control step in seconds.
        v_max, w_max : float
            The robot's speed and turn-rate limits.
        """
        if len(inputs) == 0:
            return 0.0
        worst = float((np.abs(inputs) - self.input_bounds(v_max, w_max)).max())
        rate = self.rate_bounds(dt)
        if rate is not None and len(inputs) > 1:
            worst = max(worst, float((np.abs(np.diff(inputs, axis=0)) - rate).max()))
        C, h = self.state_rows(v_max, w_max)
        if len(h):
            worst = max(worst, float((np.abs(states @ C.T) - h).max()))
        return max(0.0, worst)

    # Between the model and the rest ----------------------------------------------------------
    @abstractmethod
    def velocities(self, states: Array, inputs: Array) -> Array:
        """The forward speed v (m/s) and turn rate w (rad/s), (..., 2).

        Parameters
        ----------
        states : array (..., nx)
            States (a model with speed states reads them from there).
        inputs : array (..., nu)
            The inputs applied.
        """

    @abstractmethod
    def lift(self, poses: Array, velocities: Array, dt: float) -> tuple[Array, Array]:
        """A reference in this model's states and inputs from a pose reference.

        Parameters
        ----------
        poses : array (N + 1, 3)
            Reference (x, y, theta).
        velocities : array (N, 2)
            Reference (v, w) from each pose to the next.
        dt : float
            Step in seconds.

        Returns
        -------
        states : ndarray (N + 1, nx)
        inputs : ndarray (N, nu)
        """

    def velocity_command(self, state: ArrayLike, control: ArrayLike, dt: float) -> Array:
        """The body velocity (v, w), m/s and rad/s, to hand a velocity-controlled base for the
        coming step: the speeds the model's own plant reaches at the step's end from ``state``
        under ``control`` (the input itself for the unicycle; ``v + a dt``, ``w + alpha dt``
        for a model with speed states). See :doc:`/concepts/robot`.

        Parameters
        ----------
        state : array (nx,)
            The state the step starts from (the one the controller was given).
        control : array (nu,)
            The input the controller returned.
        dt : float
            The control period, seconds.
        """
        u = np.asarray(control, dtype=float)
        return np.asarray(self.velocities(self.plant_step(state, u, dt), u), dtype=float)

    def pose(self, states: ArrayLike) -> Array:
        """Position (x, y) in metres and heading in radians, (..., 3): the first three state
        components, which every model keeps in that order (the QP's obstacle and arena rows,
        the simulation's collision check and the result's ``final_state`` rely on it).

        Parameters
        ----------
        states : array (..., nx)
            States.
        """
        return np.asarray(np.asarray(states, dtype=float)[..., :3])

    def initial_state(self, pose: ArrayLike) -> Array:
        """The state of a robot at rest at ``pose`` (x, y, theta).

        Parameters
        ----------
        pose : array (3,)
            Position in metres and heading in radians.

        Raises
        ------
        ConfigError
            ``pose`` is not three finite numbers.
        """
        try:
            given = np.asarray(pose, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            given = np.zeros(0)
        if given.shape != (3,) or not np.isfinite(given).all():
            raise ConfigError(f"pose must be three finite numbers (x, y, theta), got {pose!r}")
        s = np.zeros(self.nx)
        s[:3] = given
        return s

    @abstractmethod
    def weights(self, cost: CostWeights) -> QPWeights:
        """The QP cost weights, per state and input component, that ``cost`` gives.

        Parameters
        ----------
        cost : CostWeights
            The cost weights of the settings.
        """

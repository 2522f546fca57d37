"""Control-affine vehicle models ``xdot = f(x) + g(x) u`` and their snapshot data.

Shapes: states ``(N, n)``, controls ``(N, m)``, ``g(x)`` is ``(N, n, m)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from pfnav.errors import InputError
from pfnav.sets import Box


class ControlAffine(ABC):
    """``xdot = f(x) + g(x) u``; subclasses define :meth:`drift` and :meth:`input_matrix`."""

    state_dim: int
    control_dim: int
    #: state coordinates that are angles (wrapped into the domain's period)
    periodic: tuple[int, ...] = ()

    @abstractmethod
    def drift(self, x: np.ndarray) -> np.ndarray:
        """``f(x)``, shape ``(N, n)``."""

    @abstractmethod
    def input_matrix(self, x: np.ndarray) -> np.ndarray:
        """``g(x)``, shape ``(N, n, m)``."""

    def vector_field(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.drift(x) + np.einsum("nij,nj->ni", self.input_matrix(x), u)

    def step(self, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """One RK4 step of length ``dt`` with ``u`` held constant; shape ``(N, n)``."""
        k1 = self.vector_field(x, u)
        k2 = self.vector_field(x + 0.5 * dt * k1, u)
        k3 = self.vector_field(x + 0.5 * dt * k2, u)
        k4 = self.vector_field(x + dt * k3, u)
        return x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


class SingleIntegrator(ControlAffine):
    """``xdot = u`` in the plane (f = 0, g = I2); steps are exact."""

    state_dim = 2
    control_dim = 2

    def drift(self, x):
        return np.zeros_like(x)

    def input_matrix(self, x):
        return np.broadcast_to(np.eye(2), (x.shape[0], 2, 2))

    def step(self, x, u, dt):
        return x + dt * u


class DubinsCar(ControlAffine):
    """``x1' = u1 cos th, x2' = u1 sin th, th' = u2``; the heading (coordinate 2) is an angle.

    With ``u`` held constant over a step the motion is an arc, integrated exactly.
    """

    state_dim = 3
    control_dim = 2
    periodic = (2,)

    def drift(self, x):
        return np.zeros_like(x)

    def input_matrix(self, x):
        g = np.zeros((x.shape[0], 3, 2))
        g[:, 0, 0] = np.cos(x[:, 2])
        g[:, 1, 0] = np.sin(x[:, 2])
        g[:, 2, 1] = 1.0
        return g

    def step(self, x, u, dt):
        th, v, w = x[:, 2], u[:, 0], u[:, 1]
        dth = w * dt
        small = np.abs(dth) < 1e-8
        # exact arc: integral of (cos, sin)(th + w s) ds over [0, dt], safe as w -> 0
        safe = np.where(small, 1.0, dth)
        sinc_a = np.where(small, 1.0 - dth**2 / 6, np.sin(safe) / safe)
        cosc_a = np.where(small, dth / 2, (1.0 - np.cos(safe)) / safe)
        dx = v * dt * (np.cos(th) * sinc_a - np.sin(th) * cosc_a)
        dy = v * dt * (np.sin(th) * sinc_a + np.cos(th) * cosc_a)
        return np.column_stack([x[:, 0] + dx, x[:, 1] + dy, th + dth])

    def curvature(self, u) -> np.ndarray:
        """Path curvature ``|u2| / |u1|`` of controls ``u`` (shape ``(N, 2)``), shape ``(N,)``.

        ``inf`` where the car turns on the spot (``u1 = 0``, ``u2 != 0``), 0 where it stands
        still, so a bound ``<= 1/C`` cannot be met by turning without moving.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        speed, turn = np.abs(u[:, 0]), np.abs(u[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = turn / speed
        return np.where(turn == 0, 0.0, kappa)


class LinearSystem(ControlAffine):
    """``xdot = A x + B u`` (for analytic tests: its generators are known in closed form)."""

    periodic = ()

    def __init__(self, A, B):
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        if self.A.ndim != 2 or self.A.shape[0] != self.A.shape[1]:
            raise InputError(f"A has shape {self.A.shape}; expected (n, n)")
        if self.B.ndim != 2 or self.B.shape[0] != self.A.shape[0]:
            raise InputError(f"B has shape {self.B.shape}; expected ({self.A.shape[0]}, m)")
        self.state_dim = self.A.shape[0]
        self.control_dim = self.B.shape[1]

    def drift(self, x):
        return x @ self.A.T

    def input_matrix(self, x):
        return np.broadcast_to(self.B, (x.shape[0],) + self.B.shape)


DYNAMICS = {"single_integrator": SingleIntegrator, "dubins": DubinsCar}


def make_dynamics(spec) -> ControlAffine:
    """Build a model from the config's ``dynamics: {kind: ...}``."""
    kind = spec["kind"] if isinstance(spec, dict) else spec
    if kind not in DYNAMICS:
        raise InputError(f"dynamics kind {kind!r}; expected one of {sorted(DYNAMICS)}")
    return DYNAMICS[kind]()


@dataclass(frozen=True)
class SnapshotData:
    """One-step snapshot pairs for EDMD.

    Attributes
    ----------
    x : ndarray, shape (Q, n)
        Sample states.
    y : ndarray, shape (m + 1, Q, n)
        ``y[0]``: one step with ``u = 0``; ``y[j]``: one step with ``u = e_j``.
    dt : float
    """

    x: np.ndarray
    y: np.ndarray
    dt: float

    @property
    def n_samples(self) -> int:
        return self.x.shape[0]


def sample_states(domain: Box, n_samples: int, seed: int, sampling: str = "sobol") -> np.ndarray:
    """Samples of the box, shape ``(n_samples, n)``.

    ``"sobol"`` (scrambled, seeded) covers the box more evenly than ``"uniform"`` and so
    lowers the variance of the EDMD Gram matrices for the same number of samples.
    """
    if n_samples < 1:
        raise InputError(f"n_samples={n_samples!r}; expected a positive integer")
    if sampling == "uniform":
        return domain.sample(n_samples, np.random.default_rng(seed))
    if sampling == "sobol":
        # draw a power of two (Sobol's balance holds for those), keep the first n_samples
        m = int(np.ceil(np.log2(n_samples)))
        unit = qmc.Sobol(d=domain.dim, scramble=True, seed=seed).random_base2(m)[:n_samples]
        return domain.lower + unit * domain.widths
    raise InputError(f"sampling={sampling!r}; expected 'sobol' or 'uniform'")


def generate_snapshots(
    dynamics: ControlAffine,
    domain: Box,
    n_samples: int,
    dt: float,
    seed: int,
    sampling: str = "sobol",
) -> SnapshotData:
    """Sample states and step each once with ``u = 0`` and with ``u = e_j``."""
    if not dt > 0:
        raise InputError(f"dt={dt!r}; expected a positive time step")
    x = sample_states(domain, n_samples, seed, sampling)
    m = dynamics.control_dim
    ys = []
    for j in range(m + 1):
        u = np.zeros((n_samples, m))
        if j > 0:
            u[:, j - 1] = 1.0
        ys.append(domain.wrap(dynamics.step(x, u, dt)))
    return SnapshotData(x=x, y=np.stack(ys), dt=float(dt))

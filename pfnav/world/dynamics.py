"""Control-affine vehicle models ``xdot = f(x) + g(x) u`` and their snapshot data.

Shapes: states ``(N, n)``, controls ``(N, m)``, ``g(x)`` is ``(N, n, m)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.world.sets import Box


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
        from scipy.stats import qmc  # here: importing scipy.stats costs 1.5 s a process

        unit = qmc.Sobol(d=domain.dim, scramble=True, seed=seed).random_base2(m)[:n_samples]
        return domain.lower + unit * domain.widths
    raise InputError(f"sampling={sampling!r}; expected 'sobol' or 'uniform'")


#: stream labels of the seeded generators (so that noise draws never reuse the sampling's)
NOISE_STREAM = 1
POLICY_STREAM = 2


def check_noise(noise, dim: int, name: str = "noise") -> np.ndarray:
    """Noise intensity ``s`` (state units per sqrt(second)) as an array of shape ``(n,)``,
    from a scalar or one value per coordinate; every value finite and ``>= 0``."""
    from pfnav.world.noise import intensity

    return intensity(0.0 if noise is None else noise, dim, name)


def generate_snapshots(
    dynamics: ControlAffine,
    domain: Box,
    n_samples: int,
    dt: float,
    seed: int,
    sampling: str = "sobol",
    noise=0.0,
) -> SnapshotData:
    """Sample states and step each once with ``u = 0`` and with ``u = e_j``.

    ``noise`` ``s`` (scalar or per coordinate, state units per sqrt(second), or a
    :class:`pfnav.world.noise.NoiseModel` ``s(x)``) adds process noise
    ``dx = (f + g u) dt + s(x) dW`` to every step (Euler-Maruyama, Ito, on top of the
    deterministic step: ``+ s(x) sqrt(dt) xi`` with ``s`` at the step's start, ``xi``
    standard normal, drawn from a generator seeded by ``(seed, NOISE_STREAM)``).
    ``noise = 0`` gives the noise-free data exactly.
    """
    if not dt > 0:
        raise InputError(f"dt={dt!r}; expected a positive time step")
    x = sample_states(domain, n_samples, seed, sampling)
    return snapshots_at(dynamics, domain, x, dt, seed, noise)


def snapshots_at(
    dynamics: ControlAffine, domain: Box, x: np.ndarray, dt: float, seed: int, noise=0.0
) -> SnapshotData:
    """Step the states ``x`` ``(Q, n)`` once with ``u = 0`` and with ``u = e_j`` (the noise
    of :func:`generate_snapshots`, seeded by ``(seed, NOISE_STREAM)``)."""
    if not dt > 0:
        raise InputError(f"dt={dt!r}; expected a positive time step")
    from pfnav.world.noise import as_noise_model

    model = as_noise_model(noise, domain.dim)
    n_samples, m = x.shape[0], dynamics.control_dim
    rng = None if model.is_zero else np.random.default_rng([int(seed), NOISE_STREAM])
    s = None if rng is None else model(x)  # Ito: the intensity at the step's start
    ys = []
    for j in range(m + 1):
        u = np.zeros((n_samples, m))
        if j > 0:
            u[:, j - 1] = 1.0
        y = dynamics.step(x, u, dt)
        if rng is not None:
            y = y + s * np.sqrt(dt) * rng.standard_normal(y.shape)
        ys.append(domain.wrap(y))
    return SnapshotData(x=x, y=np.stack(ys), dt=float(dt))


@dataclass(frozen=True)
class Drives:
    """Drives of a vehicle under a random smooth policy, one row per logged instant.

    Attributes
    ----------
    episode : ndarray (R,) of int
    t : ndarray (R,)            seconds since the episode's start
    states : ndarray (R, n)
    controls : ndarray (R, m)   control held from this row's ``t`` to the next row's
    """

    episode: np.ndarray
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray

    @property
    def n_transitions(self) -> int:
        return int(np.count_nonzero(self.episode[1:] == self.episode[:-1]))


def smooth_random_controls(
    n_episodes: int, n_steps: int, dt: float, bound, correlation_time: float, rng, n_modes: int = 4
) -> np.ndarray:
    """Smoothly varying random controls, shape ``(n_episodes, n_steps, m)``, within ``bound``.

    Each control is ``L_j tanh(z_j(t))`` with ``z_j`` a sum of ``n_modes`` sinusoids of
    random phase, random angular frequencies up to ``1 / correlation_time`` (rad/s) and unit total
    variance, plus a random offset: smooth (every derivative bounded), and spread over the
    whole range ``(-L_j, L_j)`` across episodes.
    """
    bound = np.asarray(bound, dtype=float).ravel()
    if not (np.all(np.isfinite(bound)) and np.all(bound > 0)):
        raise InputError(f"control bound {bound.tolist()}; expected positive numbers")
    if not (np.isfinite(correlation_time) and correlation_time > 0):
        raise InputError(f"correlation_time={correlation_time!r}; expected a positive number")
    m = bound.size
    t = dt * np.arange(n_steps)
    freq = rng.random((n_episodes, 1, m, n_modes)) / correlation_time
    phase = 2 * np.pi * rng.random((n_episodes, 1, m, n_modes))
    amp = rng.standard_normal((n_episodes, 1, m, n_modes)) * np.sqrt(2.0 / n_modes)
    offset = rng.standard_normal((n_episodes, 1, m))
    z = offset + (amp * np.sin(freq * t[None, :, None, None] + phase)).sum(-1)
    return bound * np.tanh(z)


def random_policy_drives(
    dynamics: ControlAffine,
    domain: Box,
    n_episodes: int,
    n_steps: int,
    dt: float,
    control_bound,
    seed: int,
    correlation_time: float = 0.5,
    noise=0.0,
) -> Drives:
    """Drives started across ``domain`` under :func:`smooth_random_controls`.

    Starts are scrambled-Sobol samples of the box (seed ``seed``); each episode takes up
    to ``n_steps`` steps of ``dt`` with the control held over each step (the model's exact
    step, plus process noise ``noise`` as in :func:`generate_snapshots`, stream
    ``(seed, NOISE_STREAM)``), and ends at its last state inside the domain (a drive that
    leaves ``X`` is cut there). Periodic coordinates are wrapped.
    """
    if int(n_episodes) < 1 or int(n_steps) < 1:
        raise InputError(
            f"n_episodes={n_episodes!r}, n_steps={n_steps!r}; expected positive integers"
        )
    if not dt > 0:
        raise InputError(f"dt={dt!r}; expected a positive time step")
    from pfnav.world.noise import as_noise_model

    model = as_noise_model(noise, domain.dim)
    bound = np.broadcast_to(np.asarray(control_bound, dtype=float), (dynamics.control_dim,))
    rng = np.random.default_rng([int(seed), POLICY_STREAM])
    noise_rng = np.random.default_rng([int(seed), NOISE_STREAM])
    u = smooth_random_controls(n_episodes, n_steps, dt, bound, correlation_time, rng)
    x = sample_states(domain, n_episodes, seed, "sobol")
    states = np.full((n_episodes, n_steps + 1, domain.dim), np.nan)
    states[:, 0] = x
    alive = np.ones(n_episodes, dtype=bool)
    length = np.full(n_episodes, n_steps + 1)
    for k in range(n_steps):
        y = dynamics.step(x, u[:, k], dt)
        if not model.is_zero:  # Ito: the intensity at the step's start
            y = y + model(x) * np.sqrt(dt) * noise_rng.standard_normal(y.shape)
        y = domain.wrap(y)
        out = alive & ~domain.contains(y)
        length[out] = k + 1
        alive &= ~out
        x = np.where(alive[:, None], y, x)
        states[alive, k + 1] = y[alive]
    rows = np.arange(n_steps + 1)[None, :] < length[:, None]  # (E, K+1)
    ep = np.broadcast_to(np.arange(n_episodes)[:, None], rows.shape)[rows]
    t = np.broadcast_to(dt * np.arange(n_steps + 1)[None, :], rows.shape)[rows]
    controls = np.concatenate([u, np.full((n_episodes, 1, bound.size), 0.0)], axis=1)
    return Drives(ep.astype(int), t, states[rows], controls[rows])

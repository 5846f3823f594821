"""Sloshing modes of an upright cylindrical container and their mechanical equivalents.

Seed 001 eqs. 1-2, seed 003 eqs. 1-4, seed 000 section 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal
from scipy.special import jnp_zeros

from planner import defaults
from planner.errors import InvalidInput

WATER_DENSITY = 998.2  # [kg/m^3] at 20 degC


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidInput(f"{name} must be a positive finite number, got {value!r}", field=name)
    return float(value)


def _csch(x: float) -> float:
    """1 / sinh(x) for x > 0, without overflow (0 beyond sinh's float range)."""
    return 0.0 if x > 700.0 else 1.0 / math.sinh(x)


def _sech(x: float) -> float:
    return 0.0 if x > 700.0 else 1.0 / math.cosh(x)


@dataclass(frozen=True)
class Container:
    """An upright cylindrical container partly filled with liquid.

    radius: R [m]; fill_height: h, liquid depth at rest [m]; height: wall height [m] (the rim is
    ``height - fill_height`` above the liquid at rest); kinematic_viscosity: nu [m^2/s];
    density [kg/m^3]; gravity: g [m/s^2].
    """

    radius: float
    fill_height: float
    height: float = defaults.CONTAINER_HEIGHT
    kinematic_viscosity: float = defaults.WATER_KINEMATIC_VISCOSITY
    density: float = WATER_DENSITY
    gravity: float = defaults.GRAVITY

    def __post_init__(self) -> None:
        # positive in any unit system; the API holds SI values to their physical ranges
        # (planner.defaults.MIN_LENGTH, MIN_GRAVITY) and modes() refuses a degenerate mode
        for name in (
            "radius",
            "fill_height",
            "height",
            "kinematic_viscosity",
            "density",
            "gravity",
        ):
            _positive(name, getattr(self, name))
        if self.fill_height > self.height:
            raise InvalidInput(
                f"fill_height {self.fill_height} m exceeds the container height {self.height} m "
                f"(height defaults to {defaults.CONTAINER_HEIGHT} m): the liquid would overflow",
                field="fill_height",
            )

    @property
    def liquid_mass(self) -> float:
        """Mass of the liquid [kg]."""
        return self.density * math.pi * self.radius**2 * self.fill_height

    @property
    def freeboard(self) -> float:
        """Distance from the liquid at rest to the rim [m]."""
        return self.height - self.fill_height


@dataclass(frozen=True)
class SloshMode:
    """One asymmetric (m = 1) sloshing mode and its mechanical equivalents.

    xi: n-th zero of J1' [-]; omega [rad/s]; zeta: damping ratio [-];
    pendulum_length: g / omega^2 [m]; mass_fraction: sloshing mass / liquid mass [-];
    mass [kg], stiffness [N/m], damping [N s/m]: the mass-spring-damper of seed 003 section 2.
    """

    index: int
    xi: float
    omega: float
    zeta: float
    pendulum_length: float
    mass_fraction: float
    mass: float
    stiffness: float
    damping: float

    @property
    def frequency_hz(self) -> float:
        return self.omega / (2.0 * math.pi)


def bessel_roots(n_modes: int) -> np.ndarray:
    """First ``n_modes`` positive zeros of J1' (xi_1 = 1.8412, ...)."""
    if n_modes < 1:
        raise InvalidInput(f"n_modes must be at least 1, got {n_modes}", field="n_modes")
    return jnp_zeros(1, n_modes)


def natural_frequency(container: Container, xi: float, gravity: float | None = None) -> float:
    """omega_n = sqrt(g xi_n / R tanh(xi_n h / R)) [rad/s] (seed 001 eq. 1, seed 003 eq. 1).

    ``gravity`` overrides the container's g, e.g. with the effective g + z'' (seed 000 sec. 4).
    """
    g = container.gravity if gravity is None else gravity
    if g <= 0.0:
        raise InvalidInput(f"effective gravity must be positive, got {g} m/s^2", field="gravity")
    r, h = container.radius, container.fill_height
    return math.sqrt(g * xi / r * math.tanh(xi * h / r))


def damping_ratio(container: Container, xi: float = 1.8412) -> float:
    """Damping ratio of a sloshing mode from the liquid's viscosity (Stokes boundary layer).

    zeta = 0.92 sqrt(nu / sqrt(g R^3)) [1 + 0.318 / sinh(xi h/R) (1 + (1 - h/R) / cosh(xi h/R))]

    Seed 001 eq. 2 prints ``sqrt(nu / sqrt(R^3 g))`` (dimensionless: nu [m^2/s] over
    sqrt(R^3 g) [m^2/s]) but drops the inner ``1 +`` of the bracket; seed 003 eq. 2 has the bracket
    right but prints ``sqrt(nu / (g R^3))``, which has units s/m^2. The form above takes the
    dimensionless prefactor of seed 001 (2.89/pi = 0.92) and the bracket of seed 003; it
    reproduces the "Model" damping column of seed 001 Table 1 (0.0052, 0.0037, 0.0033).
    The fit is published for the first mode (xi = 1.84); higher modes use the same form with their
    own xi (an extrapolation: the boundary-layer scaling, not a published fit).
    """
    r, h, nu, g = (
        container.radius,
        container.fill_height,
        container.kinematic_viscosity,
        container.gravity,
    )
    x = xi * h / r
    bracket = 1.0 + 0.318 * _csch(x) * (1.0 + (1.0 - h / r) * _sech(x))
    return 0.92 * math.sqrt(nu / math.sqrt(g * r**3)) * bracket


def mass_fraction(container: Container, xi: float) -> float:
    """Sloshing mass of a mode over the liquid mass: 2 R tanh(xi h/R) / (xi (xi^2 - 1) h)."""
    r, h = container.radius, container.fill_height
    return 2.0 * r * math.tanh(xi * h / r) / (xi * (xi**2 - 1.0) * h)


def modes(container: Container, n_modes: int = 1) -> tuple[SloshMode, ...]:
    """The first ``n_modes`` asymmetric sloshing modes of ``container``."""
    out = []
    for i, xi in enumerate(map(float, bessel_roots(n_modes)), start=1):
        omega = natural_frequency(container, xi)
        zeta = damping_ratio(container, xi)
        frac = mass_fraction(container, xi)
        if not (omega > 0.0 and math.isfinite(container.gravity / omega**2 + zeta + frac)):
            raise InvalidInput(
                f"the container (radius {container.radius} m, fill_height "
                f"{container.fill_height} m, gravity {container.gravity} m/s^2) has no finite "
                f"sloshing mode {i}: a value is outside its physical range",
                field="container",
            )
        m = frac * container.liquid_mass
        out.append(
            SloshMode(
                index=i,
                xi=float(xi),
                omega=omega,
                zeta=zeta,
                pendulum_length=container.gravity / omega**2,
                mass_fraction=frac,
                mass=m,
                stiffness=m * omega**2,
                damping=2.0 * zeta * omega * m,
            )
        )
    return tuple(out)


def frequency_under_vertical_acceleration(omega: float, z_acc, gravity: float = defaults.GRAVITY):
    """omega scaled by the effective gravity g + z'' (seed 000 section 4): omega sqrt(1 + z''/g).

    ``z_acc`` [m/s^2] may be an array; the result has its shape [rad/s].
    """
    g_eff = gravity + np.asarray(z_acc, dtype=float)
    if np.any(g_eff <= 0.0):
        raise InvalidInput("vertical acceleration reaches free fall (g + z'' <= 0)", field="z_acc")
    return omega * np.sqrt(g_eff / gravity)


def frequency_band(omega: float, z_acc, gravity: float = defaults.GRAVITY) -> tuple[float, float]:
    """Lowest and highest slosh frequency [rad/s] a motion with vertical accelerations sweeps."""
    w = frequency_under_vertical_acceleration(omega, z_acc, gravity)
    return float(np.min(w)), float(np.max(w))


def wave_height(displacements, container: Container, xis) -> np.ndarray:
    """Liquid height at the wall above rest from the mode displacements (seed 003 eq. 4).

    eta = 8 sum_n x_n / (xi_n (xi_n^2 - 1)) tanh(xi_n h / R).
    displacements: (n_samples, n_modes) [m] sloshing-mass displacements; returns (n_samples,) [m].
    """
    x = np.atleast_2d(np.asarray(displacements, dtype=float))
    xi = np.asarray(xis, dtype=float)
    gain = 8.0 / (xi * (xi**2 - 1.0)) * np.tanh(xi * container.fill_height / container.radius)
    return x @ gain


def msd_response(
    times: np.ndarray, container_acc: np.ndarray, slosh_modes: tuple[SloshMode, ...]
) -> np.ndarray:
    """Displacements of the sloshing masses, x_n'' + 2 zeta_n omega_n x_n' + omega_n^2 x_n = -a
    (seed 003 eq. 3), from rest, for a container acceleration sampled on ``times``.

    times: (n_samples,) [s]; container_acc: (n_samples,) [m/s^2] along one horizontal axis, taken
    piecewise linear between samples (exact discretisation by scipy's lsim);
    returns (n_samples, n_modes) [m].
    """
    t = np.asarray(times, dtype=float)
    a = np.asarray(container_acc, dtype=float)
    out = np.empty((t.size, len(slosh_modes)))
    for j, m in enumerate(slosh_modes):
        sys = signal.StateSpace(
            [[0.0, 1.0], [-(m.omega**2), -2.0 * m.zeta * m.omega]],
            [[0.0], [-1.0]],
            [[1.0, 0.0]],
            0.0,
        )
        _, y, _ = signal.lsim(sys, a, t, interp=True)
        out[:, j] = y
    return out

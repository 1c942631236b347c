"""Liquid in a carried cup: the first sloshing mode as a pendulum, and the spill sensor.

MuJoCo has no fluid solver (DESIGN.md, "Liquid"), so the liquid is its equivalent mechanical
model: the first antisymmetric sloshing mode of an upright circular cylinder as a pendulum
(Abramson 1966, NASA SP-106; Ibrahim 2005, "Liquid Sloshing Dynamics", ch. 7). For a cup of
radius R filled to height h:

    omega^2 = (g xi / R) tanh(xi h / R),  xi = 1.8412 (first zero of J1'),
    L = g / omega^2,
    m1 / m = 2 R / (xi (xi^2 - 1) h) tanh(xi h / R).

The pendulum (a spherical pendulum, length L) hangs from a pivot fixed in the cup; its state is
the unit vector n from the pivot to the bob (n = (0, 0, -1) at rest) and its rate n'. The cup
only translates (the arm keeps it upright), so in the cup's frame the bob feels the effective
gravity G = g_vec - a_cup, and with a viscous damping of the bob's motion relative to the cup:

    n'' = (I - n n^T) G / L - |n'|^2 n - 2 zeta omega n'

(the tangential part of G, the centripetal term that keeps |n| = 1, and the damping that gives
the linearised mode the damping ratio zeta). This form has no coordinate singularity, so even a
violent trial that empties the cup stays finite. Damping chosen: zeta = 0.01, twice the Stokes
boundary-layer estimate for water in an 8 cm cup (about 0.005, Ibrahim 2005 sec. 7.5), for the
contact line and the conductive ring. The mass m1 drops out of the motion (only the reaction on
the arm needs it).

Free surface at the wall. In linear theory the first mode's surface is
eta(r, phi) = A J1(xi r / R) cos phi. For a vertical-walled flat-bottomed cup the liquid's
horizontal moment is rho int x eta dA = rho pi R^3 A J2(xi) / xi, and the equivalent model
must give the same moment, m1 x1 with x1 = L sin(theta) the bob's horizontal displacement.
Eliminating A with eta_wall = A J1(xi) and the formulas above:

    eta_wall = kappa R sin(theta),  kappa = 2 J1(xi) / (xi (xi^2 - 1) J2(xi)) = 0.8368,

with sin(theta) = |horizontal part of n| (largest around the wall, whatever the direction of
swing; taken as 1 once the bob swings above the pivot).

Spill sensor (thesis Fig. 31): a conductive ring of width w at the top edge of the cup; the
circuit (9 V battery, 10 MOhm resistor) reads 0 V until the liquid touches the ring and about
9 V once the liquid reaches the rim. Modelled as U_s = U_max clip((eta_wall - (d - w)) / w, 0, 1),
d = H - h the freeboard. U_0 is the threshold over which liquid counts as spilled.

Integration (:func:`simulate_slosh`): classic RK4 on a uniform grid with the cup acceleration
held constant over each step (zero-order hold), vectorised over K rollouts, n projected back to
the unit sphere (and n' to its tangent plane) after every step. A violent trial (a start or a
stop at speed, an impulse) can whirl the pendulum far past the spill, where the model means
nothing and RK4 would go unstable: |n'| is capped at 10 omega, about 30x the rate at which the
liquid reaches the rim; the sensor reads 9 V long before the cap acts. The reference is MuJoCo: the
same pendulum on two hinges (:func:`slosh_pendulum_mjcf`) with gravity set to G before each
step; without damping both integrate the same equations of motion (tests/sim/test_slosh.py
compares the bob's path, and checks the damped decay rate against zeta omega).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import jv

from core.errors import InvalidParameter, ShapeMismatch

__all__ = [
    "XI",
    "KAPPA",
    "RATE_CAP",
    "SloshParams",
    "SloshTrace",
    "slosh_rhs",
    "rest_state",
    "wall_height",
    "sensor_voltage",
    "simulate_slosh",
    "slosh_pendulum_mjcf",
]

XI = 1.8412
"""First zero of J1', the first antisymmetric mode of a cylinder (dimensionless)."""

RATE_CAP = 10.0
"""|n'| is capped at RATE_CAP omega (see :func:`simulate_slosh`)."""

KAPPA = float(2.0 * jv(1, XI) / (XI * (XI**2 - 1.0) * jv(2, XI)))
"""Wall elevation per unit R sin(theta) of the pendulum (dimensionless, ~0.837)."""


@dataclass(frozen=True)
class SloshParams:
    """A cylindrical cup with liquid and its spill sensor.

    Attributes:
        radius: inner radius R [m].
        fill_height: liquid depth h at rest [m].
        cup_height: inner height H (rim above the bottom) [m].
        damping_ratio: zeta of the linearised first mode (dimensionless).
        gravity: g [m/s^2].
        ring_width: width w of the conductive ring below the rim [m].
        u_max: sensor voltage when the liquid reaches the rim [V].
        threshold: U_0, voltage above which liquid counts as spilled [V].
    """

    radius: float = 0.04
    fill_height: float = 0.09
    cup_height: float = 0.10
    damping_ratio: float = 0.01
    gravity: float = 9.81
    ring_width: float = 0.002
    u_max: float = 9.0
    threshold: float = 4.5

    def __post_init__(self) -> None:
        for name in ("radius", "fill_height", "cup_height", "gravity", "ring_width", "u_max"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidParameter(f"{name} must be > 0, got {v!r}")
        if not self.fill_height < self.cup_height:
            raise InvalidParameter(
                f"fill_height must be below cup_height={self.cup_height} m, "
                f"got {self.fill_height}"
            )
        if not self.ring_width <= self.freeboard:
            raise InvalidParameter(
                f"ring_width must be <= the freeboard {self.freeboard:.4g} m, got {self.ring_width}"
            )
        if not (np.isfinite(self.damping_ratio) and 0 <= self.damping_ratio < 1):
            raise InvalidParameter(f"damping_ratio must be in [0, 1), got {self.damping_ratio}")
        if not 0 < self.threshold < self.u_max:
            raise InvalidParameter(
                f"threshold must be in (0, u_max={self.u_max}) V, got {self.threshold}"
            )

    @property
    def omega(self) -> float:
        """Natural frequency of the first mode [rad/s]: omega^2 = (g xi / R) tanh(xi h / R)."""
        r, h = self.radius, self.fill_height
        return float(np.sqrt(self.gravity * XI / r * np.tanh(XI * h / r)))

    @property
    def length(self) -> float:
        """Pendulum length L = g / omega^2 [m]."""
        return self.gravity / self.omega**2

    @property
    def mass_ratio(self) -> float:
        """Sloshing mass fraction m1 / m = 2 R / (xi (xi^2 - 1) h) tanh(xi h / R)."""
        r, h = self.radius, self.fill_height
        return float(2.0 * r / (XI * (XI**2 - 1.0) * h) * np.tanh(XI * h / r))

    @property
    def freeboard(self) -> float:
        """Freeboard d = H - h: how far the surface may rise at the wall to reach the rim [m]."""
        return self.cup_height - self.fill_height

    @property
    def spill_angle(self) -> float:
        """Pendulum angle [rad] at which the wall elevation reaches the rim."""
        s = self.freeboard / (KAPPA * self.radius)
        return float(np.arcsin(s)) if s < 1 else float(np.pi / 2)


@dataclass(frozen=True)
class SloshTrace:
    """K simulated cups on a time grid t_n = n dt, n = 0 .. T.

    Attributes:
        t: (T + 1,) time [s].
        state: (K, T + 1, 6) pendulum state: bob direction n (3,) and its rate n' (3,) [1/s].
        wall: (K, T + 1) highest surface elevation at the wall above the rest level [m].
        voltage: (K, T + 1) spill-sensor voltage U_s [V].
    """

    t: np.ndarray
    state: np.ndarray
    wall: np.ndarray
    voltage: np.ndarray

    def spilled(self, params: SloshParams) -> np.ndarray:
        """(K,) True where U_s exceeded U_0 at some time."""
        return np.max(self.voltage, axis=1) > params.threshold


def slosh_rhs(state: np.ndarray, accel: np.ndarray, params: SloshParams) -> np.ndarray:
    """Time derivative of the pendulum state for a translating cup (module docstring).

    Args:
        state: (K, 6) bob direction n (unit) and its rate n' [1/s].
        accel: (K, 3) cup acceleration in the world frame [m/s^2] (z up).
        params: the cup.

    Returns:
        (K, 6) d state / dt.
    """
    g_eff = -np.asarray(accel, float)
    g_eff[..., 2] -= params.gravity
    return _rhs(np.asarray(state, float), g_eff, 2.0 * params.damping_ratio * params.omega,
                1.0 / params.length)


def _rhs(s: np.ndarray, g: np.ndarray, c: float, inv_l: float) -> np.ndarray:
    return _rhs_gl(s, g * inv_l, c)


def _rhs_gl(s: np.ndarray, gl: np.ndarray, c: float) -> np.ndarray:
    """The state's rate (K, 6) from the state (K, 6) and G / L (K, 3) [1/s^2]."""
    n, dn = s[:, :3], s[:, 3:]
    out = np.empty_like(s)
    out[:, :3] = dn
    out[:, 3:] = gl - (gl * n).sum(1)[:, None] * n - (dn * dn).sum(1)[:, None] * n - c * dn
    return out


def rest_state(k: int) -> np.ndarray:
    """(k, 6) pendulums at rest: n = (0, 0, -1), n' = 0."""
    s = np.zeros((k, 6))
    s[:, 2] = -1.0
    return s


def wall_height(state: np.ndarray, params: SloshParams) -> np.ndarray:
    """Highest surface elevation at the wall, eta = kappa R sin(theta) [m], (...,)."""
    n = state[..., :3]
    horizontal = np.sqrt(n[..., 0] ** 2 + n[..., 1] ** 2)
    return KAPPA * params.radius * np.where(n[..., 2] < 0, np.minimum(horizontal, 1.0), 1.0)


def sensor_voltage(wall: np.ndarray, params: SloshParams) -> np.ndarray:
    """Spill sensor U_s = U_max clip((eta - (d - w)) / w, 0, 1) [V] (thesis Fig. 31)."""
    rise = (np.asarray(wall, float) - (params.freeboard - params.ring_width)) / params.ring_width
    return params.u_max * np.clip(rise, 0.0, 1.0)


def simulate_slosh(accel: np.ndarray, dt: float, params: SloshParams,
                   state0: np.ndarray | None = None) -> SloshTrace:
    """Integrate K cups driven by their accelerations (RK4, zero-order hold), vectorised.

    Args:
        accel: (K, T, 3) cup acceleration [m/s^2] held over [t_n, t_n + dt).
        dt: step [s].
        params: the cup.
        state0: (K, 6) initial state (default at rest, :func:`rest_state`).

    Returns:
        The trace at t_0 .. t_T.

    Raises:
        ShapeMismatch: accel is not (K, T, 3) or state0 not (K, 6).
        InvalidParameter: dt is not > 0.
    """
    accel = np.asarray(accel, float)
    if accel.ndim != 3 or accel.shape[2] != 3:
        raise ShapeMismatch(f"accel must be (K, T, 3), got {accel.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidParameter(f"dt must be > 0 s, got {dt!r}")
    k, n = accel.shape[:2]
    s = rest_state(k) if state0 is None else np.array(state0, float)
    if s.shape != (k, 6):
        raise ShapeMismatch(f"state0 must be ({k}, 6), got {s.shape}")
    out = np.empty((k, n + 1, 6))
    out[:, 0] = s
    g_eff = -accel
    g_eff[..., 2] -= params.gravity
    c, inv_l = 2.0 * params.damping_ratio * params.omega, 1.0 / params.length
    cap = RATE_CAP * params.omega
    gl = g_eff * inv_l  # G / L of every step, once
    for i in range(n):
        s = _project(_rk4(s, gl[:, i], dt, c), cap)
        out[:, i + 1] = s
    wall = wall_height(out, params)
    return SloshTrace(np.arange(n + 1) * dt, out, wall, sensor_voltage(wall, params))


def _project(s: np.ndarray, rate_cap: float) -> np.ndarray:
    """Put n back on the unit sphere, n' into its tangent plane, and |n'| under the cap."""
    out = np.empty_like(s)
    n = out[:, :3]
    np.divide(s[:, :3], np.sqrt((s[:, :3] * s[:, :3]).sum(1, keepdims=True)), out=n)
    dn = s[:, 3:] - (s[:, 3:] * n).sum(1)[:, None] * n
    speed = np.sqrt((dn * dn).sum(1, keepdims=True))
    np.multiply(dn, np.minimum(1.0, rate_cap / np.maximum(speed, 1e-300)), out=out[:, 3:])
    return out


def _rk4(s: np.ndarray, gl: np.ndarray, dt: float, c: float) -> np.ndarray:
    """One RK4 step of :func:`_rhs` with G / L held."""
    k1 = _rhs_gl(s, gl, c)
    k2 = _rhs_gl(s + 0.5 * dt * k1, gl, c)
    k3 = _rhs_gl(s + 0.5 * dt * k2, gl, c)
    k4 = _rhs_gl(s + dt * k3, gl, c)
    return s + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def slosh_pendulum_mjcf(params: SloshParams, dt: float, bob_mass: float = 0.1) -> str:
    """The same pendulum as a MuJoCo model: hinge ``alpha`` (y), then ``beta`` (x), a point mass.

    Drive it by setting ``model.opt.gravity`` to g_vec - a_cup before each step (the cup's frame
    is then an inertial frame with that gravity). RK4 integrator, no armature; the bob's
    rotational inertia (1e-12 kg m^2) is negligible. Joint damping 2 zeta omega m1 L^2 on both
    hinges equals the bob's viscous damping for small swings only (at a tilt beta the viscous
    damping acts on alpha' with a factor cos^2 beta), so compare with zero damping for equality.

    Args:
        params: the cup.
        dt: time step [s].
        bob_mass: m1 [kg] (the motion does not depend on it).

    Returns:
        The MJCF document.
    """
    length = params.length
    damping = 2.0 * params.damping_ratio * params.omega * bob_mass * length**2
    joint = f'damping="{damping!r}" armature="0"'
    return (
        f'<mujoco model="slosh_pendulum"><option timestep="{dt!r}" integrator="RK4"/>'
        "<worldbody><body name=\"gimbal\">"
        f'<joint name="alpha" type="hinge" axis="0 1 0" {joint}/>'
        '<inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>'
        f'<body name="bob"><joint name="beta" type="hinge" axis="1 0 0" {joint}/>'
        f'<inertial pos="0 0 {-length!r}" mass="{bob_mass!r}" diaginertia="1e-12 1e-12 1e-12"/>'
        "</body></body></worldbody></mujoco>"
    )

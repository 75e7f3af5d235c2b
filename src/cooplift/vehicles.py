"""Named vehicles: the mass, inertia, rotors, motors and aerodynamic coefficients of one
quadcopter (the models are in :mod:`cooplift.models.rotors` and :mod:`cooplift.models.vehicle`,
the parameters and their sources in docs/vehicles.md).

    >>> from cooplift.vehicles import vehicle
    >>> cf = vehicle("crazyflie")
    >>> round(cf.hover_speed(), 2)        # rad/s, sqrt(m g / (n k_eta))
    1788.55

``vehicle(name, **changes)`` returns a named set, with fields replaced; every set is checked
when it is made (:meth:`Vehicle.__post_init__`), a bad field a one-line ValueError naming it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .models import rotor_layout as rot

G = 9.81   # m/s^2, the gravity of RotorPy's Multirotor and of the scenarios' default


@dataclass(frozen=True, eq=False)   # eq on array fields would be ambiguous
class Vehicle:
    """One quadcopter, SI units. ``arms`` (n, 3): rotor hubs in the body frame from the centre
    of mass (m); ``directions`` (n,): +1 or -1, the sign of each rotor's drag torque about the
    body z axis; ``k_eta`` (N/(rad/s)^2), ``k_m`` (N m/(rad/s)^2): thrust and drag-torque
    coefficients; ``k_d``, ``k_z`` (N/(rad/s)/(m/s)): rotor drag in the rotor plane and along
    its axis; ``k_flap`` (N m/(rad/s)/(m/s)): flapping moment; ``c_d`` (3,) (N/(m/s)^2):
    parasitic frame drag; ``tau_m`` (s): motor time constant; ``omega_min``, ``omega_max``
    (rad/s): rotor speed limits."""

    name: str
    mass: float
    inertia: np.ndarray              # (3, 3), kg m^2
    arms: np.ndarray
    directions: np.ndarray
    k_eta: float
    k_m: float
    k_d: float
    k_z: float
    k_flap: float
    c_d: np.ndarray
    tau_m: float
    omega_min: float
    omega_max: float
    source: str = ""

    def __post_init__(self):
        fix = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        inertia = np.asarray(self.inertia, dtype=float)
        fix("inertia", np.diag(inertia) if inertia.shape == (3,) else inertia)
        fix("arms", np.asarray(self.arms, dtype=float))
        fix("directions", np.asarray(self.directions, dtype=float))
        fix("c_d", np.asarray(self.c_d, dtype=float))
        for k in ("mass", "tau_m"):
            if not getattr(self, k) > 0.0:
                raise ValueError(f"vehicle {self.name!r}: {k} must be > 0, got {getattr(self, k)}")
        for k in ("k_eta", "k_m", "k_d", "k_z", "k_flap", "omega_min"):
            if not getattr(self, k) >= 0.0:
                raise ValueError(f"vehicle {self.name!r}: {k} must be >= 0, got {getattr(self, k)}")
        if not self.k_eta > 0.0:
            raise ValueError(f"vehicle {self.name!r}: k_eta must be > 0, got {self.k_eta}")
        if self.c_d.shape != (3,) or not np.all(self.c_d >= 0.0):
            raise ValueError(f"vehicle {self.name!r}: c_d must be 3 coefficients >= 0, "
                             f"got {self.c_d.tolist()}")
        if not self.omega_max > self.omega_min:
            raise ValueError(f"vehicle {self.name!r}: omega_max must be > omega_min "
                             f"({self.omega_max} <= {self.omega_min})")
        J = self.inertia
        if J.shape != (3, 3) or not np.allclose(J, J.T) or np.linalg.eigvalsh(J).min() <= 0.0:
            raise ValueError(f"vehicle {self.name!r}: inertia must be symmetric positive "
                             f"definite (3 values or 3x3)")
        n = len(self.arms)
        if self.arms.shape != (n, 3) or self.directions.shape != (n,):
            raise ValueError(f"vehicle {self.name!r}: arms must be (n, 3) and directions (n,), "
                             f"got {self.arms.shape} and {self.directions.shape}")
        if not np.all(np.abs(self.directions) == 1.0):
            raise ValueError(f"vehicle {self.name!r}: directions must be +1 or -1, "
                             f"got {self.directions.tolist()}")
        rank = np.linalg.matrix_rank(self.allocation())
        if rank < 4:
            raise ValueError(f"vehicle {self.name!r}: arms/directions/k_m give a mixer matrix of "
                             f"rank {rank} < 4 (thrust, roll, pitch and yaw not independent)")

    @property
    def n_rotors(self):
        return len(self.arms)

    def allocation(self):
        """A (4, n): rotor thrusts -> (T, M) (:func:`cooplift.models.rotors.allocation`)."""
        return rot.allocation(self.arms, self.directions, self.k_eta, self.k_m)

    def mixer(self):
        """The mixer (n, 4), A^+ (:func:`cooplift.models.rotor_layout.mixer_matrix`)."""
        return rot.mixer_matrix(self.allocation())

    def hover_speed(self, g=G):
        """Rotor speed (rad/s) at which n equal rotors carry the weight, sqrt(m g / (n k_eta))."""
        return float(np.sqrt(self.mass * g / (self.n_rotors * self.k_eta)))

    def coefficients(self, aero=True):
        """The coefficient vector of the compiled right-hand side (models.vehicle.C_*)."""
        from .models import vehicle as veh
        return veh.coefficients(self, aero)


_CF_ARMS, _CF_DIRS = rot.x_layout(0.043)
_HB_ARMS, _HB_DIRS = rot.x_layout(0.17)

#: The named vehicles. Sources: RotorPy 1.1.1 (Folk et al. 2023),
#: rotorpy/vehicles/crazyflie_params.py and hummingbird_params.py.
VEHICLES = {
    # Bitcraze Crazyflie 2.x, RotorPy's crazyflie_params: inertia from Foerster, "System
    # Identification of the Crazyflie 2.0 Nano Quadrocopter" (ETH 2015); k_eta from 14.5 g of
    # thrust at 2500 rad/s; k_d, k_z, c_d RotorPy's own estimates ("k_drag is mostly made up").
    "crazyflie": Vehicle(
        name="crazyflie", mass=0.03, inertia=[1.43e-5, 1.43e-5, 2.89e-5],
        arms=_CF_ARMS, directions=_CF_DIRS, k_eta=2.3e-8, k_m=7.8e-10,
        k_d=10.2506e-7, k_z=7.553e-7, k_flap=0.0, c_d=[0.5e-2, 0.5e-2, 1e-2],
        tau_m=0.005, omega_min=0.0, omega_max=2500.0,
        source="RotorPy 1.1.1 crazyflie_params (Folk et al. 2023; Foerster 2015)"),
    # The thesis's agent: its mass and inertia (schema.AgentDefaults). The thesis gives no
    # rotors; ASSUMED: the AscTec Hummingbird's of RotorPy's hummingbird_params (0.17 m X
    # arms, k_eta, k_m, k_d, k_z, c_d, tau_m = 5 ms, 0..1500 rad/s): 50 N at full speed, a
    # thrust-to-weight of 4 with the 0.5 kg share of the thesis's 1.5 kg payload on each of 3.
    "thesis": Vehicle(
        name="thesis", mass=0.75, inertia=[0.0820, 0.0845, 0.1377],
        arms=_HB_ARMS, directions=_HB_DIRS, k_eta=5.57e-6, k_m=1.36e-7,
        k_d=1.19e-4, k_z=2.32e-4, k_flap=0.0, c_d=[0.5e-2, 0.5e-2, 1e-2],
        tau_m=0.005, omega_min=0.0, omega_max=1500.0,
        source="thesis mass and inertia; rotors ASSUMED: RotorPy 1.1.1 hummingbird_params"),
}


def vehicle(name, **changes):
    """The named vehicle ("crazyflie", "thesis"), with ``changes`` to its fields (checked)."""
    if name not in VEHICLES:
        raise ValueError(f"vehicle: unknown name {name!r}; known: {', '.join(VEHICLES)}")
    unknown = set(changes) - {f.name for f in dataclasses.fields(Vehicle)}
    if unknown:
        raise ValueError(f"vehicle {name!r}: no field {sorted(unknown)[0]!r}")
    return dataclasses.replace(VEHICLES[name], **changes)

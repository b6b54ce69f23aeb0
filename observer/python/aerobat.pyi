"""Compiled Aerobat dynamics, the momentum observer, rig logs and the MLP regression on numpy arrays.

Every bad input raises ValueError with the message the `aerobat` CLI gives (a missing file
raises FileNotFoundError). Batched calls release the GIL.
"""

import os
from typing import Any, Mapping, Optional, Union, final

import numpy as np
import numpy.typing as npt

_Array = npt.NDArray[np.float64]

# A log: a CSV path, or a mapping of column name to 1-D float64 values (dict, DataFrame).
_LogLike = Union[str, "os.PathLike[str]", Mapping[str, npt.ArrayLike]]

__all__ = ["Model", "Regressor", "models", "observe", "read_log", "read_log_frame"]

def models() -> list[str]:
    """Names of the compiled models, in file-name order."""

@final
class Model:
    """A compiled model: ``Model("aerobat")``.

    A state is ``(R, p, theta, v)`` for a floating base (R: (3, 3) body-to-world rotation,
    p: (3,) world position of the root's origin, theta: (nj,) joint angles in the order of
    ``coordinates``, v: (nv,) = [omega_B body frame, pdot_B world frame, thetadot]) and
    ``(theta, v)`` for a fixed base; ``mass_matrix`` and ``gravity`` take no v. Arrays are
    float64 and C-contiguous; a leading axis N makes a batch (every array then has it),
    evaluated with the GIL released. Results are new float64 arrays, (nv, nv) and (nv,), with
    a leading N for a batch, or ``out=``: an existing array of the result's shape (a tuple of
    three for ``mass_coriolis_gravity``), C-contiguous and writeable, filled and returned.
    """

    def __new__(cls, name: str) -> "Model":
        """Opens compiled model ``name``; ValueError lists the available ones."""
    @property
    def name(self) -> str:
        """The model's name."""
    @property
    def nv(self) -> int:
        """Number of generalized velocities (6 + nj for a floating base, nj for a fixed one)."""
    @property
    def nj(self) -> int:
        """Number of joint coordinates."""
    @property
    def total_mass(self) -> float:
        """Total mass of the tree (kg)."""
    @property
    def g(self) -> float:
        """Gravity g (m/s^2), along -e3 of the world."""
    @property
    def coordinates(self) -> list[str]:
        """Joint coordinate names, in the order of theta."""
    @property
    def floating(self) -> bool:
        """True for a floating base (state ``(R, p, theta, v)``), False for a fixed one."""
    def mass_matrix(self, *state: _Array, out: Optional[_Array] = None) -> _Array:
        """Mass matrix M(q): ``mass_matrix(R, p, theta)`` or ``mass_matrix(theta)``; (nv, nv)."""
    def coriolis_matrix(self, *state: _Array, out: Optional[_Array] = None) -> _Array:
        """Coriolis matrix C(q, v), with Mdot = C + C^T; (nv, nv)."""
    def gravity(self, *state: _Array, out: Optional[_Array] = None) -> _Array:
        """Generalized gravity G(q): ``gravity(R, p, theta)`` or ``gravity(theta)``; (nv,)."""
    def bias(self, *state: _Array, out: Optional[_Array] = None) -> _Array:
        """Bias forces C(q, v) v + G(q); (nv,)."""
    def momentum(self, *state: _Array, out: Optional[_Array] = None) -> _Array:
        """Generalized momentum M(q) v; (nv,)."""
    def observer_vector(self, *state: _Array, out: Optional[_Array] = None) -> _Array:
        """The momentum observer's drift term C^T(q, v) v - G(q); (nv,)."""
    def mass_coriolis_gravity(
        self, *state: _Array, out: Optional[tuple[_Array, _Array, _Array]] = None
    ) -> tuple[_Array, _Array, _Array]:
        """``(M, C, G)`` in one fused pass."""
    def _time_rust_loop(self, *state: _Array, reps: int = 5) -> list[float]:
        """Benchmark support: seconds of each of ``reps`` runs of the plain Rust loop
        ``states.iter().map(mass_coriolis_gravity).collect()`` over the same states."""

def read_log(path: Union[str, "os.PathLike[str]"]) -> dict[str, _Array]:
    """Reads a rig log with the CLI's strict reader; ``{column: float64 array}`` in file order."""

def read_log_frame(path: Union[str, "os.PathLike[str]"]) -> Any:
    """``read_log(path)`` as a ``pandas.DataFrame``; ImportError without pandas."""

def observe(
    log: _LogLike,
    mode: str = "loadcell",
    gain: float = 500.0,
    velocity: str = "zero-phase",
    velocity_window: float = 0.007,
    smoothing: str = "zero-phase",
) -> dict[str, _Array]:
    """The momentum observer over an Aerobat log, as ``aerobat observe``: columns t, fx, fy, fz
    (and tx, ty, tz except in ``joints`` mode)."""

@final
class Regressor:
    """A trained MLP regression (the file ``aerobat train`` writes)."""

    @staticmethod
    def load(path: Union[str, "os.PathLike[str]"]) -> "Regressor":
        """Loads and validates a model file."""
    @property
    def features(self) -> str:
        """The feature set: ``paper`` or ``phase``."""
    @property
    def inputs(self) -> list[str]:
        """The network's inputs, in order."""
    @property
    def columns(self) -> list[str]:
        """The log columns the features are computed from."""
    def predict(self, log: _LogLike) -> dict[str, _Array]:
        """Forces t, fx, fy, fz for every sample of ``log``, as ``aerobat predict`` writes them."""

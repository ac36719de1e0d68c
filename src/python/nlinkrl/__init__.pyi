# Type stubs of nlinkrl's public API (the implementation: __init__.py).
from os import PathLike
from typing import Any, Callable, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from ._nlinkrl import ArgumentTypeError as ArgumentTypeError
from ._nlinkrl import Policy as Policy
from ._nlinkrl import _VectorEnv

__version__: str
AUTORESET_MODES: tuple[str, str, str]

AutoresetArg = Union[Literal["next-step", "same-step", "disabled"], Any]
Seed = Union[None, int, Sequence[Optional[int]]]

class Box:
    shape: tuple[int, ...]
    dtype: np.dtype
    low: np.ndarray
    high: np.ndarray
    def __init__(self, low: float, high: float, shape: Sequence[int], dtype: Any = ..., seed: Optional[int] = ...) -> None: ...
    def seed(self, seed: Optional[int] = ...) -> list[Optional[int]]: ...
    def sample(self) -> np.ndarray: ...
    def contains(self, x: Any) -> bool: ...

class VectorEnv(_VectorEnv):
    metadata: dict[str, Any]
    render_mode: Optional[str]
    single_observation_space: Any
    single_action_space: Any
    observation_space: Any
    action_space: Any
    def __init__(self, links: int = 1, num_envs: int = 1, seed: int = 0, autoreset_mode: AutoresetArg = "next-step",
                 render_mode: Optional[Literal["rgb_array"]] = None, *, autoreset: Optional[bool] = None,
                 cart_mass: float = ..., link_mass: float = ..., link_length: float = ..., gravity: float = ...,
                 length_scale: float = ..., mass_scale: float = ..., friction: float = ..., friction_eps: float = ...,
                 friction_law: Literal["tanh", "linear"] = ..., integrator: Literal["rk4", "generalized-alpha"] = ...,
                 rho_inf: float = ..., substeps: int = ..., dt: float = ..., force_max: float = ..., chi_x: float = ...,
                 chi_phi: float = ..., max_test_error: float = ..., w_p: float = ..., max_episode_steps: int = ...,
                 x_init: float = ..., time_limit: bool = ...) -> None: ...
    def reset(self, *, seed: Seed = None, options: Optional[dict[str, Any]] = None) -> tuple[np.ndarray, dict]: ...
    def step(self, actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]: ...
    def close(self) -> None: ...
    def set_assistance(self, values: Sequence[float], zeta: float = 0.1) -> None: ...
    def set_spring_dampers(self, stiffness: Sequence[float], damping: Sequence[float]) -> None: ...
    def render(self) -> Optional[tuple[np.ndarray, ...]]: ...

def autoreset_mode_value(mode: str) -> Any: ...
def load_policy(path: Union[str, bytes, PathLike], torchscript: bool = False) -> Policy: ...
def default_n_test(links: int) -> int: ...
def evaluate(act: Callable[[np.ndarray], npt.ArrayLike], links: int = 1, *, seed: int = 0, n_test: Optional[int] = None,
             n_eval: int = 5000, required: Optional[int] = None, test_error: Literal["positions", "state"] = "positions",
             blowup: float = 100.0, **options: Any) -> dict[str, Any]: ...
def make_gymnasium_env(links: int = 1, num_envs: int = 1, seed: int = 0, **options: Any) -> Any: ...

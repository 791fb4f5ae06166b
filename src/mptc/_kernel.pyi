"""Type stub of the compiled kernel (src/mptc/_kernel.cpp); see mptc.kernel."""

import numpy as np

source_sha256: str
variant: str  # "portable", "v3" (mptc._kernel_v3) or "native"

def build_flags() -> str: ...
def cpu_features() -> list[tuple[str, bool]]: ...
def stacked_terms(
    Minv: np.ndarray,
    C: np.ndarray,
    tau_g: np.ndarray,
    v: np.ndarray,
    JJ: np.ndarray,
    buf: np.ndarray,
    sizes: list[int],
    gains: np.ndarray,
    pmask: np.ndarray,
    eps_rel: float,
) -> (
    tuple[
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
    ]
    | None
): ...
def qp_cost(
    T: np.ndarray, U: np.ndarray, W: np.ndarray, f_des: np.ndarray, eps: float
) -> tuple[np.ndarray, np.ndarray]: ...
def qp_cost_pwow(
    JMinv: np.ndarray,
    Lc: np.ndarray,
    sizes: list[int],
    psi_rows: np.ndarray,
    L: np.ndarray,
    n_base: int,
    f_des: np.ndarray,
    eps: float,
) -> tuple[np.ndarray, np.ndarray]: ...
def joint_acceleration_bounds(
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray]: ...
def joint_limit_excess(
    qdd: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    inv_2a: np.ndarray,
    dt: float,
    any_position: bool,
) -> np.ndarray: ...

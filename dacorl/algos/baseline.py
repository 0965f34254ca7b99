"""LLIRL's linear feature baseline: a state-value estimate linear in features of the
observation and the time step, refitted by ridge least squares on every batch. PPO uses it
(the paper's Table X); REINFORCE can (``algo.baseline=linear``, a named variant: the paper's
REINFORCE has none)."""

from __future__ import annotations

import numpy as np


def baseline_features(obs: np.ndarray, time_scale: float = 100.0) -> np.ndarray:
    """LLIRL's baseline features (H, B, 2 * obs_dim + 4) of observations (H, B, obs_dim)."""
    h, b, _ = obs.shape
    t = np.broadcast_to((np.arange(h, dtype=np.float64) / time_scale)[:, None, None], (h, b, 1))
    return np.concatenate([obs, obs**2, t, t**2, t**3, np.ones((h, b, 1))], axis=2)


class LinearFeatureBaseline:
    """State-value baseline linear in :func:`baseline_features`, refitted every iteration."""

    def __init__(self, ridge: float = 1e-5):
        self.ridge = ridge
        self.weights: np.ndarray | None = None

    def fit(
        self,
        obs: np.ndarray,
        returns: np.ndarray,
        mask: np.ndarray,
        features: np.ndarray | None = None,
    ) -> np.ndarray:
        """Ridge least squares ``(X^T X + ridge I) w = X^T G`` over the valid steps
        (``features``: ``baseline_features(obs)``, if the caller has them already)."""
        x = (baseline_features(obs) if features is None else features)[mask]
        y = returns[mask]
        xtx, xty = x.T @ x, x.T @ y
        if not (np.isfinite(xtx).all() and np.isfinite(xty).all()):
            # OpenBLAS's lstsq never returns on inf/NaN input (a hang, not an error)
            raise FloatingPointError(
                "linear baseline: non-finite observations or returns (the simulation diverged)"
            )
        ridge = self.ridge
        eye = np.eye(len(xtx))
        # Raise the ridge (as LLIRL does) if the normal equations are too ill-posed to solve.
        for _ in range(5):
            try:
                w = np.linalg.lstsq(xtx + ridge * eye, xty, rcond=None)[0]
            except np.linalg.LinAlgError:
                w = None
            if w is not None and np.isfinite(w).all():
                break
            ridge *= 10
        else:
            w = np.zeros(len(xtx))
        self.weights = w
        return w

    def predict(self, obs: np.ndarray, features: np.ndarray | None = None) -> np.ndarray:
        """Values (H, B) of observations (H, B, obs_dim)."""
        if self.weights is None:
            return np.zeros(obs.shape[:2])
        return (baseline_features(obs) if features is None else features) @ self.weights


def explained_variance(returns: np.ndarray, values: np.ndarray) -> float:
    """``1 - Var(G - V) / Var(G)`` over the valid steps (0 when the returns do not vary)."""
    var_g = returns.var()
    return float(1.0 - (returns - values).var() / var_g) if var_g > 0 else 0.0

"""2-D point navigation with goals and puddles, LLIRL semantics (SPEC 1.2).

One implementation of the dynamics, :func:`navigation_step`, serves both the batched simulator
used for training and evaluation and the single-task gymnasium env offered to users.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from dacorl.envs.base import BatchDynamics, TaskFamily

MAX_SPEED = 0.1
PUDDLE_RADII = np.array([0.1, 0.15, 0.2])
GOAL_TOLERANCE = 0.01
CONTROL_COST = 0.01

# type -> (start, fixed goal or None, has puddles, goal taken from params, blocked-step penalty)
_TYPES = {
    1: dict(start=(0.0, 0.0), goal=None, puddles=False, penalty=0.0, param_dim=2),
    2: dict(start=(-0.5, -0.5), goal=(0.5, 0.5), puddles=True, penalty=0.0, param_dim=6),
    3: dict(start=(0.0, 0.0), goal=None, puddles=True, penalty=-0.1, param_dim=8),
}


def split_params(nav_type: int, params: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Goals (B, 2) and puddle centres (B, 3, 2) (or None) from parameter vectors (B, p).

    Layout: Type I ``[gx, gy]``; Type II ``[c1x, c1y, c2x, c2y, c3x, c3y]``;
    Type III the three puddle centres followed by ``[gx, gy]``.
    """
    spec = _TYPES[nav_type]
    params = np.atleast_2d(params)
    b = len(params)
    centres = params[:, :6].reshape(b, 3, 2) if spec["puddles"] else None
    if spec["goal"] is not None:
        goals = np.broadcast_to(np.asarray(spec["goal"]), (b, 2))
    else:
        goals = params[:, -2:]
    return goals, centres


def navigation_step(
    pos: np.ndarray,
    actions: np.ndarray,
    goals: np.ndarray,
    centres: np.ndarray | None,
    penalty: float,
):
    """One step of B episodes. Returns (new positions, rewards, reached-goal flags).

    The action is clipped to [-0.1, 0.1] per axis; a step whose candidate position lies in a
    puddle (distance to its centre <= radius) is blocked and the agent stays put. The reward is
    ``-||s' - g|| - 0.01 ||clip(a)||^2`` plus ``penalty`` on a blocked step; the episode ends
    when the post-step position is within 0.01 of the goal on each axis.
    """
    a = np.clip(actions, -MAX_SPEED, MAX_SPEED)
    cand = pos + a
    if centres is not None:
        dist_to_centres = np.linalg.norm(cand[:, None, :] - centres, axis=2)  # (B, 3)
        blocked = (dist_to_centres <= PUDDLE_RADII).any(axis=1)
        new = np.where(blocked[:, None], pos, cand)
    else:
        blocked = np.zeros(len(pos), dtype=bool)
        new = cand
    diff = new - goals
    reward = -np.sqrt((diff**2).sum(axis=1)) - CONTROL_COST * (a**2).sum(axis=1)
    if penalty:
        reward = reward + penalty * blocked
    reached = (np.abs(diff) < GOAL_TOLERANCE).all(axis=1)
    return new, reward, reached


class NavigationDynamics(BatchDynamics):
    def __init__(self, nav_type: int, params: np.ndarray):
        spec = _TYPES[nav_type]
        self.goals, self.centres = split_params(nav_type, params)
        self.penalty = spec["penalty"]
        self.start = np.broadcast_to(
            np.asarray(spec["start"], dtype=np.float64), (len(self.goals), 2)
        )
        self.pos = self.start.copy()

    def reset(self) -> np.ndarray:
        self.pos = self.start.copy()
        return self.pos.copy()

    def step(self, actions, active):
        # Stepping all B rows is cheaper than gathering the active ones at this size.
        new, reward, reached = navigation_step(
            self.pos, actions, self.goals, self.centres, self.penalty
        )
        self.pos = np.where(active[:, None], new, self.pos)
        return self.pos.copy(), reward, reached


class NavigationFamily(TaskFamily):
    def __init__(self, nav_type: int, horizon: int = 100):
        if nav_type not in _TYPES:
            raise ValueError(f"nav_type must be one of 1, 2, 3 (got {nav_type})")
        spec = _TYPES[nav_type]
        self.nav_type = nav_type
        self.name = f"navigation_type{nav_type}"
        self.raw_obs_dim = 2
        self.act_dim = 2
        self.param_dim = spec["param_dim"]
        self.horizon = horizon
        self.param_low = np.full(self.param_dim, -0.5)
        self.param_high = np.full(self.param_dim, 0.5)
        self.action_low = np.full(2, -MAX_SPEED)
        self.action_high = np.full(2, MAX_SPEED)
        self.start = np.asarray(spec["start"])

    def is_valid(self, params: np.ndarray) -> bool:
        _, centres = split_params(self.nav_type, params)
        if centres is None:
            return True
        return bool((np.linalg.norm(centres[0] - self.start, axis=1) > PUDDLE_RADII).all())

    def make_dynamics(self, params, rng):
        return NavigationDynamics(self.nav_type, params)


class NavigationEnv(gym.Env):
    """Single-task navigation for users: raw 2-D position observations.

    ``gymnasium.make("dacorl/Navigation-v0", nav_type=1, task=[0.3, -0.2])``; the registration
    adds the 100-step truncation.
    """

    metadata = {"render_modes": []}

    def __init__(self, nav_type: int = 1, task=None):
        self.family = NavigationFamily(nav_type)
        if task is None:
            task = np.zeros(self.family.param_dim)
        task = np.asarray(task, dtype=np.float64).reshape(1, -1)
        if task.shape[1] != self.family.param_dim:
            raise ValueError(
                f"task for nav_type={nav_type} needs {self.family.param_dim} "
                f"values (got {task.shape[1]})"
            )
        if not self.family.is_valid(task[0]):
            raise ValueError("task puddles cover the start position")
        self.task = task[0]
        self._dyn = NavigationDynamics(nav_type, task)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.action_space = gym.spaces.Box(-MAX_SPEED, MAX_SPEED, (2,), np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._dyn.reset()[0], {}

    def step(self, action):
        obs, reward, reached = self._dyn.step(
            np.asarray(action, dtype=np.float64)[None], np.ones(1, dtype=bool)
        )
        return obs[0], float(reward[0]), bool(reached[0]), False, {}

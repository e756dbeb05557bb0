"""A mission driven by outside actions, one step at a time: what both environments wrap.

:class:`SwarmCore` runs a :class:`~bmo3d.mission.run.MissionRun` with the actions in the
planner's place: each step is :meth:`MissionRun.sense` (faults, the scan, the readings), one radio
round in which every working robot broadcasts its position estimate and reading, the actions
turned into targets, and :meth:`MissionRun.finish` (the robots fly them through the simulator's
safety layer, the record and score). The same loop as ``bmo3d run``, so the same physics, faults,
sensing noise, odometry and radio.

Observation of robot i (float32, ``4 + 5 k`` values, what it can know): its position estimate
(x, y, z, mission frame, m), its reading, and the ``k`` strongest messages it received this step,
strongest first, each (dx, dy, dz) from its own estimate to the sender's reported one (m), the
sender's reading and 1; the rows past what it received are zeros (the 1 is the mask).

Action of robot i: a target offset (m) from its position estimate in the planning dimensions (x, y
on the ground and water, x, y, z for flying kinds), each within ``[-max_offset, max_offset]``
(default the mission's ``bmo.step_size``); or, with ``action="velocity"`` and ``step_s``, a velocity
(m/s) held for the step. Out-of-bounds values are clipped (``info["clipped"]``); NaN, infinities,
a wrong shape or an unknown agent are refused with one ``ValueError`` naming what was wrong.

Reward of robot i (:func:`bmo3d.algorithm.scoring.robot_rewards`): 1 within the mission's detection
radius of a source, else minus its distance to the nearest source over the arena's largest side;
0 on fields without sources. Replace it with ``reward=callable(run, record) -> (N,)``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from bmo3d.algorithm import scoring
from bmo3d.algorithm.plan import Plan
from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import load_mission
from bmo3d.mission.run import MissionRun
from bmo3d.mission.schema import Mission
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.world import World


def as_mission(mission, overrides: list[str] | None = None) -> Mission:
    """A loaded mission from a built-in name, a path or a :class:`Mission` (overrides: ``--set`` items)."""
    if isinstance(mission, Mission):
        if overrides:
            raise BmoInputError("overrides: give them with a mission name or path, not a loaded Mission")
        return mission
    if isinstance(mission, (str, Path)):
        return load_mission(mission, overrides)
    raise BmoInputError(f"mission: expected a built-in name, a path or a Mission, got {type(mission).__name__}")


class SwarmCore:
    """One mission stepped by actions (see the module docstring). Arrays are batch-first (N, ...)."""

    def __init__(
        self,
        mission,
        *,
        overrides: list[str] | None = None,
        k_messages: int = 4,
        max_offset: float | None = None,
        action: str = "offset",
        step_s: float | None = None,
        safety: bool = True,
        reward=None,
        seed: int | None = None,
    ):
        self.mission = as_mission(mission, overrides)
        m = self.mission
        if not (isinstance(k_messages, int) and k_messages >= 0):
            raise BmoInputError(f"k_messages: expected an integer >= 0, got {k_messages!r}")
        if step_s is not None and not (np.isfinite(step_s) and step_s > 0):
            raise BmoInputError(f"step_s: expected a number of seconds > 0, got {step_s!r}")
        if action not in ("offset", "velocity"):
            raise BmoInputError(f"action: expected 'offset' or 'velocity', got {action!r}")
        if action == "velocity" and step_s is None:
            raise BmoInputError("action: 'velocity' needs step_s (the time each velocity is held)")
        self.n = m.vehicles.count
        self.k = k_messages
        self.step_s = step_s
        self.action = action
        self.max_offset = float(m.bmo.step_size if max_offset is None else max_offset)
        if not (np.isfinite(self.max_offset) and self.max_offset > 0):
            raise BmoInputError(f"max_offset: expected a number of metres > 0, got {max_offset!r}")
        #: the action's bound: metres, or m/s for velocities
        self.action_bound = self.max_offset / step_s if action == "velocity" and step_s else self.max_offset
        self.safety = bool(safety)
        self.reward_fn = reward
        self.seed = m.seed if seed is None else int(seed)
        self.run: MissionRun | None = None
        self.obs_dim = 4 + 5 * self.k

    # --- the loop ---------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start the mission anew (``seed``: a new run seed; else the last one); (N, obs_dim) observations."""
        if seed is not None:
            self.seed = int(seed)
        self.run = MissionRun(self.mission, seed=self.seed)
        if not self.safety and isinstance(self.run.world, World):
            self.run.world.safety = False
        self.dim = self.run.planner.dim
        self.terminated = ~self.run.alive.copy()
        self._begin()
        return self.obs

    def _begin(self) -> None:
        run = self._need_run()
        self._true, self._fitness = run.sense()
        est = run.loc.estimates
        inbox = run.channel.broadcast(run.alive, self._true, "env", pos=est, fit=self._fitness)
        self.obs = observations(est, self._fitness, inbox["pos"][0], inbox["fit"][0], inbox.valid, self.k)

    def _need_run(self) -> MissionRun:
        if self.run is None:
            raise RuntimeError("step() before reset(): call reset() first")
        return self.run

    @property
    def done(self) -> bool:
        return self.run is not None and (self.run.done or bool(self.terminated.all()))

    def check_actions(self, actions) -> tuple[np.ndarray, np.ndarray]:
        """``actions`` (N, dim) as floats within bounds and which robots' were clipped; ValueError if not numbers."""
        a = as_numbers(actions, "actions")
        if a.shape != (self.n, self.dim):
            raise ValueError(f"actions: expected shape ({self.n}, {self.dim}), got {a.shape}")
        if not np.isfinite(a).all():
            bad = sorted({int(i) for i in np.flatnonzero(~np.isfinite(a).all(axis=1))})
            raise ValueError(f"actions: expected finite numbers, got NaN or infinity for robots {bad}")
        b = self.action_bound
        clipped = np.any(np.abs(a) > b, axis=1)
        return np.clip(a, -b, b), clipped

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, dict]:
        """One mission iteration with ``actions`` (N, dim): (observations, rewards (N,), info)."""
        run = self._need_run()
        if self.done:
            raise RuntimeError("step() after the episode ended: call reset()")
        a, clipped = self.check_actions(actions)
        offset = a * self.step_s if self.action == "velocity" else a
        est = run.loc.estimates[:, : self.dim]
        alive = run.alive.copy()
        offset[~alive] = 0.0
        targets = run.planner.space.contain(est + offset)
        moves = targets - est
        idx = np.arange(self.n)
        moving = alive & (np.linalg.norm(moves, axis=1) > 0)
        plan = Plan(run.planner.state, self._fitness, idx, targets, moves, targets)
        asked = run.planner.goals(self._true, replace(plan, moves=offset))
        rec = run.finish(self._true, self._fitness, plan, moving=moving, duration_s=self.step_s)
        given = getattr(run.world, "targets_adjusted", None)
        change = np.zeros(self.n)
        if given is not None:  # what the fence and the separation made of each asked target
            flown = given + run.offset
            d = self.dim if not kind_spec(run.kind).flies else 2
            change = np.linalg.norm((flown - asked)[:, :d], axis=1)
        rewards = self.rewards(rec)
        info = {
            "clipped": clipped,
            "safety_change_m": change,
            "collisions": int(getattr(run.world, "collision_events", 0)),
        }
        if not run.done:
            self._begin()  # the next iteration's sensing: a robot a fault stops now terminates with this step
        self.terminated = ~run.alive
        return self.obs, rewards, info

    def rewards(self, rec) -> np.ndarray:
        run = self._need_run()
        if self.reward_fn is not None:
            r = np.asarray(self.reward_fn(run, rec), dtype=float).reshape(-1)
            if r.shape != (self.n,):
                raise ValueError(f"reward: expected ({self.n},) rewards from the reward callable, got {r.shape}")
            return r
        scale = (
            float(max(self.mission.arena.size)) if self.mission.arena.shape != "sphere" else self.mission.arena.radius
        )
        return scoring.robot_rewards(
            rec.positions,
            rec.sources,
            self.mission.success.detection_radius,
            scale,
            scoring.mission_distance(run.sphere),
        )

    # --- bounds -------------------------------------------------------------------------------
    def position_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) low and high of a position estimate (m): the arena, floor to ceiling (a margin for odometry)."""
        a = self.mission.arena
        if a.shape == "sphere":
            r = 2.0 * a.radius
            return np.full(3, -r), np.full(3, r)
        span = float(max(a.size))
        lo = np.array([*a.origin, 0.0]) - span
        hi = np.array([a.origin[0] + a.size[0], a.origin[1] + a.size[1], a.ceiling]) + span
        return lo, hi


def as_numbers(value, what: str) -> np.ndarray:
    """``value`` as a float array; a ``ValueError`` naming ``what`` if it holds anything but numbers."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected numbers, got {type(value).__name__} {value!r:.60}") from None


def observations(est, fitness, sent_pos, sent_fit, valid, k: int) -> np.ndarray:
    """(N, 4 + 5k) float32: own estimate (3), reading, and the k strongest received messages (module docstring).

    ``sent_pos`` (N, d) and ``sent_fit`` (N,) are what each robot sent (row 0 of the inbox's tables:
    every row of them is the senders' values), ``valid`` (N, N) who received whose. Every receiver
    ranks the senders the same way, so one sort of the N senders orders every inbox; ties go to the
    lower sender index. O(N^2) in the (N, N) ``valid`` mask, no (N, N) sort.
    """
    n = len(est)
    f = np.nan_to_num(np.asarray(fitness, dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
    out = np.zeros((n, 4 + 5 * k))
    out[:, : min(3, est.shape[1])] = est[:, :3]
    out[:, 3] = f
    if k and n:
        rf = np.nan_to_num(np.asarray(sent_fit, dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
        order = np.argsort(-rf, kind="stable")  # the senders, strongest first
        heard = np.asarray(valid, dtype=bool).T[order]  # (N, N): [r, i] robot i heard the r-th strongest
        rank = np.cumsum(heard, axis=0, dtype=np.int32)  # down the columns: numpy's fast axis for this
        cols, rows = np.nonzero(heard & (rank <= k))
        slot, sender = rank[cols, rows] - 1, order[cols]
        sp = np.zeros((n, 3))
        p = np.asarray(sent_pos, dtype=float)
        sp[:, : min(3, p.shape[1])] = p[:, :3]
        msg = np.zeros((n, k, 5))
        msg[rows, slot, :3] = sp[sender] - out[rows, :3]
        msg[rows, slot, 3] = rf[sender]
        msg[rows, slot, 4] = 1.0
        out[:, 4:] = msg.reshape(n, -1)
    return out.astype(np.float32)

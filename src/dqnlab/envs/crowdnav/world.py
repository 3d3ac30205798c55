"""The CrowdNav worlds: N copies of a robot, its goal, pedestrians, walls and obstacles, stepped together in NumPy.

``CrowdWorld`` is the one implementation of the dynamics, the rewards and the observation; ``CrowdNavEnv`` is it
with N = 1 and ``CrowdNavVectorEnv`` with N copies (see ``dqnlab.envs.crowdnav.env`` for what everything means).
State arrays carry a leading world dimension: robot ``(N, 2)``, pedestrians ``(N, P, 2)``, segments ``(N, S, 2)``,
beams ``(N, B)``. Each world draws from its own generator, so world i of a vector env seeded s plays exactly the
episodes of a single env seeded s + i.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dqnlab.envs.crowdnav import history, lidar, social_force

RADIUS_M = 0.3  # robot and pedestrians
DISCOMFORT_M = 0.2  # a gap between bodies below this is uncomfortable (the literature's discomfort distance)
CIRCLE_RADIUS_M = 4.0
CIRCLE_NOISE_M = 0.5  # start positions uniform within +-0.5 m of the circle point in x and y (CrowdNav's noise)
GOAL_PATIENCE_S = 20.0  # room: a pedestrian that has not reached its goal in this time gets a new one
SPEED_LEVELS = (1.0, 0.5, 0.0)  # the slow-down option: full, half, stop
SCENARIOS = ("circle_crossing", "room")
REWARD_TYPES = ("crowdnav", "study3")
GOAL_REWARD, COLLISION_REWARD, DISCOMFORT_SCALE = 1.0, -0.25, 0.5  # reward_type="crowdnav"
# reward_type="study3" (study 003): per step (turn reference - w) * scale, and the collision and goal rewards
STUDY3_TURN_REF, STUDY3_TURN_SCALE, STUDY3_COLLISION, STUDY3_GOAL = 0.3, 15.0, -200.0, 500.0
GOAL_SCALE_M = 10.0  # the goal distance is observed in units of 10 m
GOAL_OBS_MAX = 4.0  # ... clipped to 40 m (farther than any episode can take the robot)


@dataclass(frozen=True, kw_only=True)
class Settings:
    """The options of ``gymnasium.make("dqnlab/CrowdNav-v0", ...)`` once checked (built by ``settings``, by name)."""

    scenario: str = "circle_crossing"
    reward_type: str = "crowdnav"
    num_pedestrians: int = 5
    robot_visible: bool = False
    num_beams: int = 100
    lidar_range_m: float = 3.5
    lidar_noise_m: float = 0.0
    angular_velocity_max_rad_s: float = 1.0
    num_angular: int = 21
    slow_down: bool = False
    time_step_s: float = 0.25
    time_limit_s: float = 25.0
    robot_speed_m_s: float = 1.0
    progress_reward: float = 0.1
    substeps: int = 2
    room_size_m: float = 10.0
    num_obstacles: int = 3
    lidar_history: int = 1
    lidar_history_frame: str = "robot_then"  # or "current": earlier scans in the robot's frame now

    @property
    def num_actions(self) -> int:
        return self.num_angular * (len(SPEED_LEVELS) if self.slow_down else 1)

    @property
    def max_steps(self) -> int:
        return int(np.ceil(self.time_limit_s / self.time_step_s - 1e-9))

    @property
    def num_segments(self) -> int:
        return 4 + 4 * self.num_obstacles if self.scenario == "room" else 0

    @property
    def obs_dim(self) -> int:
        return self.num_beams * self.lidar_history + 5


def settings(scenario: str = "circle_crossing", reward_type: str = "crowdnav", num_pedestrians: int | None = None,
             robot_visible: bool = False, num_beams: int = 100, lidar_range_m: float = 3.5,
             lidar_noise_m: float = 0.0, angular_velocity_max_rad_s: float = 1.0, num_angular: int = 21,
             slow_down: bool = False, time_step_s: float = 0.25, time_limit_s: float | None = None,
             robot_speed_m_s: float | None = None, progress_reward: float = 0.1, substeps: int = 2,
             room_size_m: float = 10.0, num_obstacles: int = 3, lidar_history: int = 1,
             lidar_history_frame: str = "robot_then") -> Settings:
    """Check the keyword options and fill the scenario's defaults (None: circle_crossing 5 pedestrians, 25 s,
    1 m/s; room 10 pedestrians, 100 s, 0.2 m/s)."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario = {scenario!r}: allowed are {', '.join(map(repr, SCENARIOS))}")
    if reward_type not in REWARD_TYPES:
        raise ValueError(f"reward_type = {reward_type!r}: allowed are {', '.join(map(repr, REWARD_TYPES))}")
    if lidar_history_frame not in history.FRAMES:
        raise ValueError(f"lidar_history_frame = {lidar_history_frame!r}: allowed are "
                         f"{', '.join(map(repr, history.FRAMES))}")
    room = scenario == "room"
    num_pedestrians = (10 if room else 5) if num_pedestrians is None else int(num_pedestrians)
    time_limit_s = (100.0 if room else 25.0) if time_limit_s is None else float(time_limit_s)
    robot_speed_m_s = (0.2 if room else 1.0) if robot_speed_m_s is None else float(robot_speed_m_s)
    checks = [
        (0 <= num_pedestrians <= 100, "num_pedestrians", num_pedestrians, "0 to 100"),
        (num_beams >= 1, "num_beams", num_beams, "at least 1"),
        (0 < lidar_range_m <= 10.0, "lidar_range_m", lidar_range_m, "in (0, 10]"),
        (lidar_noise_m >= 0, "lidar_noise_m", lidar_noise_m, "0 (off) or more"),
        (angular_velocity_max_rad_s > 0, "angular_velocity_max_rad_s", angular_velocity_max_rad_s, "above 0"),
        (num_angular >= 1, "num_angular", num_angular, "at least 1"),
        (time_step_s > 0, "time_step_s", time_step_s, "above 0"),
        (time_limit_s >= time_step_s, "time_limit_s", time_limit_s, "at least one time step"),
        (0 < robot_speed_m_s <= 2.0, "robot_speed_m_s", robot_speed_m_s, "in (0, 2]"),
        (substeps >= 1, "substeps", substeps, "at least 1"),
        (room_size_m >= 6.0, "room_size_m", room_size_m, "at least 6"),
        (0 <= num_obstacles <= 10, "num_obstacles", num_obstacles, "0 to 10"),
        (1 <= lidar_history <= 16, "lidar_history", lidar_history, "1 to 16"),
    ]
    for ok, name, value, allowed in checks:
        if not ok:
            raise ValueError(f"{name} = {value!r}: must be {allowed}")
    return Settings(
        scenario=scenario, reward_type=reward_type, num_pedestrians=num_pedestrians,
        robot_visible=bool(robot_visible), num_beams=int(num_beams), lidar_range_m=float(lidar_range_m),
        lidar_noise_m=float(lidar_noise_m), angular_velocity_max_rad_s=float(angular_velocity_max_rad_s),
        num_angular=int(num_angular), slow_down=bool(slow_down), time_step_s=float(time_step_s),
        time_limit_s=time_limit_s, robot_speed_m_s=robot_speed_m_s, progress_reward=float(progress_reward),
        substeps=int(substeps), room_size_m=float(room_size_m), num_obstacles=int(num_obstacles),
        lidar_history=int(lidar_history), lidar_history_frame=lidar_history_frame)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, d: np.ndarray, dd: np.ndarray) -> np.ndarray:
    """Distance from points ``p (N, S, 2)`` (or broadcastable) to segments ``a + u d``, u in [0, 1]."""
    rel = p - a
    u = np.clip(np.einsum("nsk,nsk->ns", rel, d) / np.maximum(dd, 1e-12), 0.0, 1.0)
    away = rel - u[..., None] * d
    return np.sqrt(np.einsum("nsk,nsk->ns", away, away))


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]


class CrowdWorld:
    """N worlds of one ``Settings``. ``reset_world(i, rng)`` starts world i's episode from its generator;
    ``step(actions, active)`` advances every world one time step and returns (reward, terminated, truncated);
    ``observe(rngs)`` the observations. Episode tallies and end flags are public arrays (the infos)."""

    def __init__(self, s: Settings, num_worlds: int):
        self.s, self.n = s, num_worlds
        n, p, nb, ns = num_worlds, s.num_pedestrians, s.num_beams, s.num_segments
        self.angular = np.linspace(-s.angular_velocity_max_rad_s, s.angular_velocity_max_rad_s, s.num_angular)
        if s.num_angular == 1:
            self.angular = np.zeros(1)
        self.speeds = np.array(SPEED_LEVELS if s.slow_down else SPEED_LEVELS[:1]) * s.robot_speed_m_s
        offsets = lidar.beam_offsets(nb)
        self.beam_offsets = offsets
        self.cos_off, self.sin_off = np.cos(offsets), np.sin(offsets)
        self.robot = np.zeros((n, 2))
        self.heading = np.zeros(n)
        self.goal = np.zeros((n, 2))
        self.lin_vel = np.zeros(n)  # of the last action (0 after a reset)
        self.ang_vel = np.zeros(n)
        self.ped = np.zeros((n, p, 2))
        self.ped_vel = np.zeros((n, p, 2))
        self.ped_goal = np.zeros((n, p, 2))
        self.ped_v0 = np.full((n, p), 1.34)
        self.ped_walking = np.ones((n, p), dtype=bool)
        self.ped_goal_age = np.zeros((n, p))
        self.seg_a = np.zeros((n, ns, 2))
        self.seg_d = np.ones((n, ns, 2))
        self.seg_dd = np.ones((n, ns))
        self.boxes = np.zeros((n, s.num_obstacles if s.scenario == "room" else 0, 2, 2))  # (lower, upper) corners
        self.steps = np.zeros(n, dtype=np.int64)
        self.path_length = np.zeros(n)
        self.min_distance = np.full(n, np.inf)
        self.discomfort_steps = np.zeros(n, dtype=np.int64)
        self.success = np.zeros(n, dtype=bool)
        self.collision = np.zeros(n, dtype=bool)
        self.timeout = np.zeros(n, dtype=bool)
        self.goal_distance = np.zeros(n)
        self.ranges = np.zeros((n, nb))
        # the last lidar_history scans / range, current first; a world just reset fills it with its first scan
        self.history = np.ones((n, s.lidar_history, nb), dtype=np.float32)
        self._fresh = np.ones(n, dtype=bool)
        # lidar_history_frame="current": the scans as (pose, ranges), re-expressed in the current frame on observe
        self._past = (history.PoseScans(n, s.lidar_history, offsets, s.lidar_range_m)
                      if s.lidar_history > 1 and s.lidar_history_frame == "current" else None)
        self._move = np.zeros((n, 2))
        self._zeros = np.zeros(n, dtype=np.int64)

    # ------------------------------------------------------------------ episodes

    def reset_world(self, i: int, rng: np.random.Generator) -> None:
        """A new episode in world ``i``, drawn from ``rng`` (positions, desired speeds, obstacles, goals)."""
        s = self.s
        if s.scenario == "room":
            self._reset_room(i, rng)
        else:
            self._reset_circle(i, rng)
        self.ped_v0[i] = np.maximum(rng.normal(1.34, 0.26, s.num_pedestrians), 0.3)
        self.ped_vel[i] = 0.0
        self.ped_walking[i] = True
        self.ped_goal_age[i] = 0.0
        self.lin_vel[i] = self.ang_vel[i] = 0.0
        self.steps[i] = 0
        self.path_length[i] = 0.0
        self.min_distance[i] = np.inf
        self.discomfort_steps[i] = 0
        self.success[i] = self.collision[i] = self.timeout[i] = False
        self.goal_distance[i] = np.hypot(*(self.goal[i] - self.robot[i]))
        self._fresh[i] = True

    def _reset_circle(self, i: int, rng: np.random.Generator) -> None:
        """CrowdNav's circle crossing: the robot from (0, -4) to (0, 4) facing its goal; each pedestrian at a
        random angle on the 4 m circle, +-0.5 m of noise, its goal the opposite point, kept 0.8 m (two radii and
        the discomfort distance) from every other agent's start and goal (candidates drawn 16 at a time)."""
        self.robot[i] = (0.0, -CIRCLE_RADIUS_M)
        self.goal[i] = (0.0, CIRCLE_RADIUS_M)
        self.heading[i] = np.pi / 2
        starts = np.zeros(self.s.num_pedestrians + 1, dtype=np.complex128)  # x + iy
        starts[0] = -1j * CIRCLE_RADIUS_M
        gap = 2 * RADIUS_M + DISCOMFORT_M
        for k in range(self.s.num_pedestrians):
            for _ in range(100):  # candidates 16 at a time; the first that fits is taken
                u = rng.random((3, 16))
                cand = CIRCLE_RADIUS_M * np.exp(2j * np.pi * u[0]) + (u[1] - 0.5 + 1j * (u[2] - 0.5)) * (
                    2 * CIRCLE_NOISE_M)
                # every goal is minus its start (the robot's too), so starts apart means goals apart
                ok = np.flatnonzero(np.abs(cand[:, None] - starts[None, :k + 1]).min(axis=1) >= gap)
                if ok.size:
                    break
            starts[k + 1] = cand[ok[0] if ok.size else 0]
        self.ped[i, :, 0], self.ped[i, :, 1] = starts[1:].real, starts[1:].imag
        self.ped_goal[i] = -self.ped[i]

    def _reset_room(self, i: int, rng: np.random.Generator) -> None:
        """003's room: walls around ``room_size_m`` square, ``num_obstacles`` boxes near the middle, the robot
        1 m from a random wall facing its goal 1 m from the opposite one, pedestrians and their goals in free
        space (not in a box, 0.8 m from each other and from the robot)."""
        s = self.s
        h = s.room_size_m / 2
        corners = np.array([(-h, -h), (h, -h), (h, h), (-h, h)])
        boxes = [corners]
        spread = h - 2.5
        for _ in range(s.num_obstacles):
            c = rng.uniform(-spread, spread, 2)
            half = rng.uniform(0.25, 0.6, 2)
            boxes.append(c + half * np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)]))
        pts = np.concatenate(boxes)  # (4 + 4 k, 2): corners of each box in turn
        ends = np.concatenate([np.roll(b, -1, axis=0) for b in boxes])
        self.seg_a[i], self.seg_d[i] = pts, ends - pts
        self.seg_dd[i] = np.einsum("sk,sk->s", self.seg_d[i], self.seg_d[i])
        self.boxes[i] = np.array([(b.min(axis=0), b.max(axis=0)) for b in boxes[1:]]).reshape(-1, 2, 2)
        side = int(rng.integers(4))
        rot = np.array([[np.cos(side * np.pi / 2), -np.sin(side * np.pi / 2)],
                        [np.sin(side * np.pi / 2), np.cos(side * np.pi / 2)]])
        lat = rng.uniform(-(h - 2), h - 2, 2)
        self.robot[i] = rot @ (-(h - 1), lat[0])
        self.goal[i] = rot @ ((h - 1), lat[1])
        to_goal = self.goal[i] - self.robot[i]
        self.heading[i] = np.arctan2(to_goal[1], to_goal[0])
        taken = [self.robot[i].copy()]
        for k in range(s.num_pedestrians):
            self.ped[i, k] = self._free_point(i, rng, taken)
            taken.append(self.ped[i, k].copy())
            self.ped_goal[i, k] = self._free_point(i, rng, [])

    def _free_point(self, i: int, rng: np.random.Generator, taken: list[np.ndarray]) -> np.ndarray:
        """A point of the room 0.5 m from the walls, outside the boxes by a radius and 0.1 m, 0.8 m from
        ``taken``."""
        h = self.s.room_size_m / 2 - 0.5
        boxes = self.boxes[i]
        margin = RADIUS_M + 0.1
        gap = 2 * RADIUS_M + DISCOMFORT_M
        for _ in range(1000):
            pt = rng.uniform(-h, h, 2)
            inside = ((pt > boxes[:, 0] - margin) & (pt < boxes[:, 1] + margin)).all(axis=1).any()
            if not inside and (not taken or np.hypot(*(np.array(taken) - pt).T).min() >= gap):
                return pt
        return pt

    # ------------------------------------------------------------------ one time step

    def step(self, actions: np.ndarray, active: np.ndarray, rngs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance every world by one time step with ``actions (N,)``; new pedestrian goals are drawn only in
        ``active`` worlds (the others are about to be reset). Returns (reward, terminated, truncated)."""
        s = self.s
        dt = s.time_step_s
        na = s.num_angular
        if s.slow_down:
            w, v = self.angular[actions % na], self.speeds[actions // na]
        else:
            w, v = self.angular[actions], self.speeds[self._zeros]
        p0 = self.robot.copy()
        q0 = self.ped.copy()
        walls = (self.seg_a, self.seg_d, self.seg_dd) if s.num_segments else None
        if s.robot_visible:
            robot_vel = self.lin_vel[:, None] * np.stack([np.cos(self.heading), np.sin(self.heading)], axis=1)
            social_force.integrate(self.ped, self.ped_vel, self.ped_goal, self.ped_v0, self.ped_walking, dt,
                                   s.substeps, walls, p0, robot_vel)
        else:
            social_force.integrate(self.ped, self.ped_vel, self.ped_goal, self.ped_v0, self.ped_walking, dt,
                                   s.substeps, walls)
        # unicycle: turn at w for dt; the chord of the arc is taken along the mean heading
        mid = self.heading + (0.5 * dt) * w
        vdt = v * dt
        move = self._move
        np.multiply(vdt, np.cos(mid), out=move[:, 0])
        np.multiply(vdt, np.sin(mid), out=move[:, 1])
        self.robot += move
        self.heading = np.remainder(self.heading + dt * w + np.pi, 2 * np.pi) - np.pi
        self.lin_vel, self.ang_vel = v, w
        if self._past is not None:
            self._past.shift()
        elif s.lidar_history > 1:  # the scans move back by one; observe() writes the new one in front
            self.history[:, 1:] = self.history[:, :-1]

        gap = self._closest_gap(p0, move, q0)
        collision = gap < 0.0
        if walls is not None:
            collision |= self._hits_wall(p0, move)
        gx, gy = self.goal[:, 0] - p0[:, 0], self.goal[:, 1] - p0[:, 1]
        mx, my = move[:, 0], move[:, 1]
        along = np.minimum(np.maximum((gx * mx + gy * my) / np.maximum(mx * mx + my * my, 1e-12), 0.0), 1.0)
        reached = np.hypot(gx - along * mx, gy - along * my) < RADIUS_M
        self.steps += 1
        self.path_length += vdt
        np.minimum(self.min_distance, gap, out=self.min_distance)
        near = gap < DISCOMFORT_M
        near &= ~collision
        self.discomfort_steps += near
        self.collision = collision
        self.success = reached & ~collision
        terminated = collision | reached
        self.timeout = (self.steps >= s.max_steps) & ~terminated

        goal_distance = np.hypot(gx - mx, gy - my)
        progress = self.goal_distance - goal_distance
        self.goal_distance = goal_distance
        if s.reward_type == "study3":
            reward = ((STUDY3_TURN_REF - w) * STUDY3_TURN_SCALE + STUDY3_COLLISION * collision
                      + STUDY3_GOAL * self.success)
        else:
            reward = s.progress_reward * progress
            if near.any():
                reward += np.where(near, (gap - DISCOMFORT_M) * (DISCOMFORT_SCALE * dt), 0.0)
            if terminated.any():
                reward = np.where(collision, COLLISION_REWARD, np.where(self.success, GOAL_REWARD, 0.0)) + reward
        self._new_pedestrian_goals(active, rngs)
        return reward.astype(np.float32), terminated, self.timeout.copy()

    def _closest_gap(self, p0: np.ndarray, move: np.ndarray, q0: np.ndarray) -> np.ndarray:
        """The least gap between the robot's body and a pedestrian's over the step (N,): both move in straight
        lines from their start to their end positions, and the closest approach of the two is taken (inf with
        no pedestrians)."""
        if not self.s.num_pedestrians:
            return np.full(self.n, np.inf)
        rel0 = q0 - p0[:, None, :]  # (N, P, 2)
        drel = (self.ped - q0) - move[:, None, :]
        x0, y0, dx, dy = rel0[..., 0], rel0[..., 1], drel[..., 0], drel[..., 1]
        u = np.minimum(np.maximum(-(x0 * dx + y0 * dy) / np.maximum(dx * dx + dy * dy, 1e-12), 0.0), 1.0)
        return np.hypot(x0 + u * dx, y0 + u * dy).min(axis=1) - 2 * RADIUS_M

    def _hits_wall(self, p0: np.ndarray, move: np.ndarray) -> np.ndarray:
        """Whether the robot's body touches a wall or an obstacle edge along the step (N,): the distance between
        its path and each segment (the least of the four end-to-segment distances, 0 where they cross)."""
        a, d, dd = self.seg_a, self.seg_d, self.seg_dd
        p1 = p0 + move
        mm = np.einsum("nk,nk->n", move, move)[:, None]
        dist = np.minimum(_point_segment_distance(p0[:, None, :], a, d, dd),
                          _point_segment_distance(p1[:, None, :], a, d, dd))
        pa = a - p0[:, None, :]
        mv = np.broadcast_to(move[:, None, :], a.shape)
        dist = np.minimum(dist, _point_segment_distance(a, p0[:, None, :], mv, mm))
        dist = np.minimum(dist, _point_segment_distance(a + d, p0[:, None, :], mv, mm))
        # proper crossing: the segment's ends on either side of the path and the path's on either side of it
        c1, c2 = _cross(mv, pa), _cross(mv, pa + d)
        c3, c4 = _cross(d, -pa), _cross(d, -pa + mv)
        crossing = (c1 * c2 < 0) & (c3 * c4 < 0)
        return ((dist < RADIUS_M) | crossing).any(axis=1)

    def _new_pedestrian_goals(self, active: np.ndarray, rngs) -> None:
        """Pedestrians within a radius of their goal: in the room a new random goal (also after
        GOAL_PATIENCE_S without reaching one); in circle crossing they stop there."""
        if not self.s.num_pedestrians:
            return
        off = self.ped_goal - self.ped
        arrived = np.hypot(off[..., 0], off[..., 1]) < RADIUS_M
        if self.s.scenario != "room":
            self.ped_walking &= ~arrived
            return
        self.ped_goal_age += self.s.time_step_s
        due = (arrived | (self.ped_goal_age >= GOAL_PATIENCE_S)) & active[:, None]
        if due.any():
            for i, k in zip(*np.nonzero(due), strict=True):
                self.ped_goal[i, k] = self._free_point(int(i), rngs[i], [])
                self.ped_goal_age[i, k] = 0.0

    # ------------------------------------------------------------------ observation

    def observe(self, rngs) -> np.ndarray:
        """Observations (N, B k + 5) float32: the last k = lidar_history scans' ranges / range (current first;
        observing again without a step rewrites the current one; with lidar_history_frame "current" the
        earlier ones are re-expressed in the current robot frame, ``history.py``), goal distance / 10 m (clipped
        to 4), cos and sin of the goal bearing, linear velocity / robot speed, angular velocity / its maximum."""
        s = self.s
        rng_m = s.lidar_range_m
        r = lidar.scan(self.robot, self.heading, self.cos_off, self.sin_off, rng_m, self.ped, RADIUS_M,
                       self.seg_a if s.num_segments else None, self.seg_d)
        if s.lidar_noise_m > 0:
            noise = np.stack([g.normal(0.0, s.lidar_noise_m, s.num_beams) for g in rngs])
            r = np.clip(r + noise, 0.0, rng_m)
        self.ranges = r
        gx, gy = self.goal[:, 0] - self.robot[:, 0], self.goal[:, 1] - self.robot[:, 1]
        ch, sh = np.cos(self.heading), np.sin(self.heading)
        inv = 1.0 / np.maximum(self.goal_distance, 1e-9)
        obs = np.empty((self.n, s.obs_dim), dtype=np.float32)
        nb, k = s.num_beams, s.lidar_history
        if k == 1:
            np.multiply(r, 1.0 / rng_m, out=obs[:, :nb])
        else:
            h = self.history
            np.multiply(r, 1.0 / rng_m, out=h[:, 0])
            if self._past is not None:
                self._past.record(self.robot, self.heading, r, self._fresh)
                np.multiply(self._past.earlier(), 1.0 / rng_m, out=h[:, 1:], casting="same_kind")
            if self._fresh.any():
                h[self._fresh] = h[self._fresh, :1]
            obs[:, :nb * k] = h.reshape(self.n, nb * k)
        self._fresh[:] = False
        obs[:, -5] = np.minimum(self.goal_distance * (1.0 / GOAL_SCALE_M), GOAL_OBS_MAX)
        obs[:, -4] = (gx * ch + gy * sh) * inv  # the goal direction turned into the robot's frame
        obs[:, -3] = (gy * ch - gx * sh) * inv
        obs[:, -2] = self.lin_vel / s.robot_speed_m_s
        obs[:, -1] = self.ang_vel / s.angular_velocity_max_rad_s
        return obs

    def info_arrays(self) -> dict[str, np.ndarray]:
        """The per-world info: time, path length, least gap so far, discomfort steps, and the end flags."""
        return {"time": self.steps * self.s.time_step_s, "path_length": self.path_length.copy(),
                "min_distance": self.min_distance.copy(), "discomfort_steps": self.discomfort_steps.copy(),
                "success": self.success.copy(), "collision": self.collision.copy(), "timeout": self.timeout.copy()}

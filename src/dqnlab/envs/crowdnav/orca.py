"""Optimal reciprocal collision avoidance (ORCA; van den Berg, Guy, Lin and Manocha 2011) for the pedestrians of
all worlds at once, in NumPy, following the reference library RVO2's algorithm (agents only, no obstacles).

Each agent ``a`` takes, among its ``max_neighbors`` nearest neighbours within ``neighbor_dist``, the half-plane of
velocities ORCA^tau_ab that avoids b for ``time_horizon`` seconds when both take half the responsibility
(``u / 2`` past the truncated velocity obstacle's boundary; inside a neighbour, the obstacle of one time step), and
picks the velocity of at most ``max_speed`` closest to its preferred velocity that satisfies every half-plane: a
2D linear program solved incrementally (RVO2's ``linearProgram1/2``); where the half-planes leave nothing, the 3D
linear program that minimises the largest violation (``linearProgram3``). The settings are those the CrowdNav
simulator gives its humans (Chen, Liu, Kreiss and Alahi 2019): radius 0.3 m, preferred speed 1 m/s,
neighbour distance 10 m, 10 neighbours, time horizon 5 s (``time_horizon_obst`` 5 s concerns static obstacles, which
these worlds' ORCA pedestrians never meet: the room scenario refuses ``pedestrian_model="orca"``).

Arrays carry a leading world dimension: positions ``(N, P, 2)``. The 2D program runs for all N P agents together,
one neighbour (half-plane) at a time; the agents whose program is infeasible go through the 3D program together.
"""

from __future__ import annotations

import numpy as np

RADIUS_M = 0.3
V_PREF_M_S = 1.0
NEIGHBOR_DIST_M = 10.0
MAX_NEIGHBORS = 10
TIME_HORIZON_S = 5.0
TIME_HORIZON_OBST_S = 5.0  # CrowdNav's value; no static obstacles meet ORCA pedestrians here
SAFETY_M = 0.01  # CrowdNav adds 0.01 m to every radius it gives RVO2
RVO_EPSILON = 1e-5  # RVO2's epsilon for parallel lines


def _det(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def orca_lines(pos: np.ndarray, vel: np.ndarray, others: np.ndarray, others_vel: np.ndarray,
               others_radius: np.ndarray, not_self: np.ndarray, radius: float, dt: float, time_horizon: float,
               neighbor_dist: float, max_neighbors: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ORCA half-planes of agents ``pos``/``vel (M, 2)`` against ``others (M, Q, 2)`` (velocities
    ``others_vel``, radii ``others_radius (M, Q)``; ``not_self (M, Q)`` False for the agent itself), nearest
    first: (point ``(M, K, 2)``, direction ``(M, K, 2)``, valid ``(M, K)``), K = min(Q, max_neighbors). The
    permitted side of a line is left of its direction."""
    rel_pos = others - pos[:, None, :]  # (M, Q, 2)
    dist_sq = _dot(rel_pos, rel_pos)
    near = not_self & (dist_sq < neighbor_dist * neighbor_dist)
    k = min(others.shape[1], max_neighbors)
    key = np.where(near, dist_sq, np.inf)
    order = np.argsort(key, axis=1, kind="stable")[:, :k]  # RVO2 keeps its neighbours sorted by distance
    take = np.take_along_axis
    rel_pos = take(rel_pos, order[..., None], axis=1)
    dist_sq = take(dist_sq, order, axis=1)
    valid = take(near, order, axis=1)
    rel_vel = vel[:, None, :] - take(others_vel, order[..., None], axis=1)
    comb_r = radius + take(others_radius, order, axis=1)
    comb_r_sq = comb_r * comb_r
    inv_th = 1.0 / time_horizon

    # apart: the truncated cone; w from the cut-off circle's centre to the relative velocity
    w = rel_vel - inv_th * rel_pos
    w_len_sq = _dot(w, w)
    dot1 = _dot(w, rel_pos)
    on_circle = (dot1 < 0.0) & (dot1 * dot1 > comb_r_sq * w_len_sq)
    w_len = np.sqrt(np.maximum(w_len_sq, 1e-300))
    unit_w = w / w_len[..., None]
    circ_dir = np.stack([unit_w[..., 1], -unit_w[..., 0]], axis=-1)
    circ_u = ((comb_r * inv_th - w_len)[..., None]) * unit_w
    leg = np.sqrt(np.maximum(dist_sq - comb_r_sq, 0.0))
    px, py = rel_pos[..., 0], rel_pos[..., 1]
    safe_dsq = np.maximum(dist_sq, 1e-300)
    left = _det(rel_pos, w) > 0.0
    leg_dir = np.where(left[..., None],
                       np.stack([px * leg - py * comb_r, px * comb_r + py * leg], axis=-1),
                       -np.stack([px * leg + py * comb_r, -px * comb_r + py * leg], axis=-1)) / safe_dsq[..., None]
    leg_u = _dot(rel_vel, leg_dir)[..., None] * leg_dir - rel_vel
    direction = np.where(on_circle[..., None], circ_dir, leg_dir)
    u = np.where(on_circle[..., None], circ_u, leg_u)

    # overlapping: the velocity obstacle of one time step
    inside = dist_sq <= comb_r_sq
    if inside.any():
        w1 = rel_vel - (1.0 / dt) * rel_pos
        w1_len = np.sqrt(np.maximum(_dot(w1, w1), 1e-300))
        unit1 = w1 / w1_len[..., None]
        dir1 = np.stack([unit1[..., 1], -unit1[..., 0]], axis=-1)
        u1 = ((comb_r / dt - w1_len)[..., None]) * unit1
        direction = np.where(inside[..., None], dir1, direction)
        u = np.where(inside[..., None], u1, u)
    point = vel[:, None, :] + 0.5 * u
    return point, direction, valid


def _lp1(point: np.ndarray, direction: np.ndarray, i: int, radius: float, opt: np.ndarray,
         direction_opt: bool) -> tuple[np.ndarray, np.ndarray]:
    """RVO2's linearProgram1 for lines ``i`` of agents (M, K, 2), against their lines before i: the best point of
    line i inside the speed circle and left of the earlier lines; (ok (M,), result (M, 2))."""
    pi, di = point[:, i], direction[:, i]
    dot = _dot(pi, di)
    disc = dot * dot + radius * radius - _dot(pi, pi)
    ok = disc >= 0.0
    sq = np.sqrt(np.maximum(disc, 0.0))
    t_left, t_right = -dot - sq, -dot + sq
    if i:
        pj, dj = point[:, :i], direction[:, :i]
        den = _det(di[:, None, :], dj)  # (M, i)
        num = _det(dj, pi[:, None, :] - pj)
        parallel = np.abs(den) <= RVO_EPSILON
        ok &= ~(parallel & (num < 0.0)).any(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / np.where(parallel, 1.0, den)
        t_right = np.minimum(t_right, np.where(~parallel & (den >= 0.0), t, np.inf).min(axis=1))
        t_left = np.maximum(t_left, np.where(~parallel & (den < 0.0), t, -np.inf).max(axis=1))
        ok &= t_left <= t_right
    if direction_opt:
        t = np.where(_dot(opt, di) > 0.0, t_right, t_left)
    else:
        t = np.clip(_dot(di, opt - pi), t_left, np.maximum(t_left, t_right))
    return ok, pi + t[:, None] * di


def _lp2(point: np.ndarray, direction: np.ndarray, valid: np.ndarray, radius: float, opt: np.ndarray,
         direction_opt: bool) -> tuple[np.ndarray, np.ndarray]:
    """RVO2's linearProgram2 for M agents at once: the velocity closest to ``opt (M, 2)`` (with
    ``direction_opt``, the one furthest along the unit vector ``opt``) in the speed circle and left of every
    valid line. Returns (result (M, 2), the first line that failed, K where none did (M,))."""
    m, k = valid.shape
    if direction_opt:
        result = opt * radius
    else:
        speed = np.sqrt(_dot(opt, opt))
        result = np.where((speed > radius)[:, None], opt * (radius / np.maximum(speed, 1e-300))[:, None], opt)
    failed = np.full(m, k)
    for i in range(k):
        need = valid[:, i] & (failed == k) & (_det(direction[:, i], point[:, i] - result) > 0.0)
        if not need.any():
            continue
        ok, res = _lp1(point, direction, i, radius, opt, direction_opt)
        result = np.where((need & ok)[:, None], res, result)
        failed = np.where(need & ~ok, i, failed)
    return result, failed


def _lp3(point: np.ndarray, direction: np.ndarray, valid: np.ndarray, begin: np.ndarray, radius: float,
         result: np.ndarray) -> np.ndarray:
    """RVO2's linearProgram3 for M agents at once, each from its line ``begin (M,)`` on (where its 2D program
    failed): the velocity that minimises the largest violation of the half-planes. Line i's subproblem projects
    the lines before it onto i (a line of the same direction drops out) and asks the 2D program for the velocity
    furthest along i's inward normal."""
    m, k = valid.shape
    result = result.copy()
    distance = np.zeros(m)
    for i in range(k):
        pi, di = point[:, i], direction[:, i]
        need = valid[:, i] & (i >= begin) & (_det(di, pi - result) > distance)
        if not need.any():
            continue
        rows = np.flatnonzero(need)
        pi, di = pi[rows], di[rows]
        if i:
            pj, dj = point[rows, :i], direction[rows, :i]
            det = _det(di[:, None, :], dj)  # (R, i)
            parallel = np.abs(det) <= RVO_EPSILON
            with np.errstate(divide="ignore", invalid="ignore"):
                along = _det(dj, pi[:, None, :] - pj) / np.where(parallel, 1.0, det)
            proj_p = np.where(parallel[..., None], 0.5 * (pi[:, None, :] + pj), pi[:, None, :] + along[..., None]
                              * di[:, None, :])
            d = dj - di[:, None, :]
            proj_d = d / np.maximum(np.sqrt(_dot(d, d)), 1e-300)[..., None]
            proj_valid = valid[rows, :i] & ~(parallel & (_dot(di[:, None, :], dj) > 0.0))
        else:
            proj_p = proj_d = np.zeros((len(rows), 0, 2))
            proj_valid = np.zeros((len(rows), 0), dtype=bool)
        opt = np.stack([-di[:, 1], di[:, 0]], axis=-1)
        res, failed = _lp2(proj_p, proj_d, proj_valid, radius, opt, True)
        ok = failed == proj_valid.shape[1]  # failure can only come of rounding; RVO2 keeps the last result then
        result[rows[ok]] = res[ok]
        distance[rows] = _det(di, pi - result[rows])
    return result


def new_velocities(pos: np.ndarray, vel: np.ndarray, pref_vel: np.ndarray, radius: float, max_speed: float,
                   dt: float, others: np.ndarray | None = None, others_vel: np.ndarray | None = None,
                   others_radius: float = RADIUS_M, time_horizon: float = TIME_HORIZON_S,
                   neighbor_dist: float = NEIGHBOR_DIST_M, max_neighbors: int = MAX_NEIGHBORS) -> np.ndarray:
    """ORCA velocities ``(N, P, 2)`` of agents ``pos``/``vel (N, P, 2)`` wanting ``pref_vel``; ``others (N, R, 2)``
    with ``others_vel`` are extra agents they avoid (the robot when it is visible), treated as ORCA agents of
    radius ``others_radius`` that take half the responsibility, as CrowdNav's simulator treats its robot."""
    n, p = pos.shape[:2]
    if p == 0:
        return vel.copy()
    everyone, everyone_vel = pos, vel
    radii = np.full((n, p), radius)
    if others is not None and others.shape[1]:
        everyone = np.concatenate([pos, others], axis=1)
        everyone_vel = np.concatenate([vel, others_vel], axis=1)
        radii = np.concatenate([radii, np.full(others.shape[:2], others_radius)], axis=1)
    q = everyone.shape[1]
    m = n * p
    not_self = np.broadcast_to(~np.eye(p, q, dtype=bool), (n, p, q)).reshape(m, q)
    rep = np.repeat(np.arange(n), p)
    point, direction, valid = orca_lines(pos.reshape(m, 2), vel.reshape(m, 2), everyone[rep], everyone_vel[rep],
                                         radii[rep], not_self, radius, dt, time_horizon, neighbor_dist,
                                         max_neighbors)
    result, failed = _lp2(point, direction, valid, max_speed, pref_vel.reshape(m, 2), False)
    infeasible = np.flatnonzero(failed < valid.shape[1])
    if infeasible.size:
        result[infeasible] = _lp3(point[infeasible], direction[infeasible], valid[infeasible], failed[infeasible],
                                  max_speed, result[infeasible])
    return result.reshape(n, p, 2)


def preferred_velocities(pos: np.ndarray, goal: np.ndarray, walking: np.ndarray, v_pref: float) -> np.ndarray:
    """CrowdNav's ORCA humans: toward the goal at ``v_pref``; within ``v_pref`` x 1 s of it the offset itself per
    second (slowing down on the way in); zero for those who stand at a final goal."""
    off = goal - pos
    dist = np.sqrt(_dot(off, off))
    scale = np.where(dist > v_pref, v_pref / np.maximum(dist, 1e-12), 1.0) * walking
    return off * scale[..., None]


def step(pos: np.ndarray, vel: np.ndarray, goal: np.ndarray, walking: np.ndarray, dt: float,
         robot_pos: np.ndarray | None = None, robot_vel: np.ndarray | None = None,
         radius: float = RADIUS_M + SAFETY_M, v_pref: float = V_PREF_M_S) -> None:
    """Advance pedestrians ``pos``/``vel (N, P, 2)`` in place by one ORCA step of ``dt``: new velocities, then
    positions along them (CrowdNav moves its humans so, one simulator step per time step)."""
    pref = preferred_velocities(pos, goal, walking, v_pref)
    others = None if robot_pos is None else robot_pos[:, None, :]
    others_vel = None if robot_vel is None else robot_vel[:, None, :]
    vel[...] = new_velocities(pos, vel, pref, radius, v_pref, dt, others, others_vel, others_radius=radius)
    pos += dt * vel

"""The social force model of Helbing and Molnar (1995) for all pedestrians of all worlds at once.

Each pedestrian ``a`` accelerates toward its goal at its desired speed and is pushed away from the others and from
walls:

    dv_a/dt = (v0_a e_a - v_a) / tau  +  sum_b w(e_a, f_ab) f_ab  +  sum_B f_aB,     |v_a| <= 1.3 v0_a

* drive: ``e_a`` the unit vector to the goal, ``tau`` = 0.5 s (zero desired velocity once the goal is reached
  and no new goal is given);
* pedestrian b: ``f_ab = -grad_r V0 exp(-b/sigma)`` with V0 = 2.1 m^2/s^2, sigma = 0.3 m and the semi-minor axis
  ``2b = sqrt((|r| + |r - v_b dt_s|)^2 - |v_b dt_s|^2)`` of the ellipse toward b's next step, ``r = r_a - r_b``,
  ``dt_s`` = ``STRIDE_TIME`` (the paper's delta t: 2 s). The gradient is analytic; ``b`` is kept above a
  millimetre so that the force stays finite on b's axis of motion;
* field of view: ``w = 1`` when b lies within 100 degrees either side of ``e_a`` (200 degrees in all), 0.5 else;
* walls and obstacle edges: ``f_aB = -grad U0 exp(-d/R)``, d the distance to the nearest point of the segment,
  U0 = 10 m^2/s^2, R = 0.2 m.

Bodies do not pass through each other: where two pedestrians of radius r touch (centre distance d < 2r), the
body force and sliding friction of Helbing, Farkas and Vicsek (2000) act,

    f_ab += (k g(2r - d) n_ab + kappa g(2r - d) (v_b - v_a) . t_ab t_ab) / m,     g(x) = max(x, 0),

``n_ab`` the unit vector from b to a, ``t_ab`` its normal, k = 1.2e5 kg/s^2, kappa = 2.4e5 kg/(m s) and the
paper's mass m = 80 kg (this module works per unit mass: k/m = 1500 s^-2, kappa/m = 3000 /(m s)); against a wall
or an obstacle edge at distance d < r, ``(k g(r - d) n - kappa g(r - d) (v_a . t) t) / m``. The contact is stiff
(two bodies pressed together oscillate at sqrt(2 k/m) = 55 rad/s, and explicit steps are stable only below
2 / 55 s = 0.036 s, where a sub-step is 0.125 s), so a world where two bodies touch during the plain sub-step
(the closest approach of two bodies along their straight paths), or a body touches a wall at either end of it, is
taken again from the sub-step's start in ``CONTACT_STEP_S`` (0.025 s) micro-steps with the contact force, the
drive, social and wall-potential accelerations held at their start; the overlap the friction sees is capped at
``FRICTION_OVERLAP_MAX_M`` (0.0067 m), where one explicit micro-step would reverse the sliding rather than stop
it. Worlds where nothing touches keep the plain sub-step.

What this costs is kept to what can touch: the contact test runs only in worlds where two bodies were nearer at
the sub-step's start than two radii plus what they can close in it (h times the sum of their speeds), or a body
that near a wall. Up to ``_FIRST_FORM_MAX`` (10) pedestrians the micro-steps take the contact force as it was first
written (``body_contact``: the numbers of every scenario's default crowd stay what they were). Larger crowds take
it over the pedestrians each one can reach in the sub-step (two radii plus h times the two speed caps: the
micro-steps cap every speed, so no other pair can touch) where many worlds are micro-stepped together, each
one's terms summed in the order of the others and written with no product of two complex arrays: NumPy rounds
those otherwise in large arrays than in small ones (the first form parted world i of a vector env of 64 worlds
of 20 pedestrians from the single env seeded alike within a few steps), and this form gives a world the same
numbers however many worlds are stepped with it.

Integrated by semi-implicit Euler sub-steps (velocity first, capped, then position). Arrays carry a leading world
dimension: positions ``(N, P, 2)``, walls ``(N, S, 2, 2)``; nothing loops over pedestrians or walls.
"""

from __future__ import annotations

import numpy as np

TAU_S = 0.5
V0_M2_S2 = 2.1
SIGMA_M = 0.3
STRIDE_TIME_S = 2.0
FOV_COS = float(np.cos(np.deg2rad(100.0)))
OUT_OF_VIEW_WEIGHT = 0.5
U0_M2_S2 = 10.0
R_M = 0.2
SPEED_CAP = 1.3  # |v| <= 1.3 v0
_B_MIN_M = 1e-3
RADIUS_M = 0.3  # every pedestrian's body
MASS_KG = 80.0  # Helbing, Farkas and Vicsek (2000)
BODY_K = 1.2e5 / MASS_KG  # body force per unit mass and metre of overlap, s^-2
FRICTION_KAPPA = 2.4e5 / MASS_KG  # sliding friction per unit mass, metre of overlap and m/s of sliding, 1/(m s)
CONTACT_STEP_S = 0.025
FRICTION_OVERLAP_MAX_M = 0.5 / (FRICTION_KAPPA * CONTACT_STEP_S)
_FIRST_FORM_MAX = 10  # pedestrians: up to this many the contact force as first written (``body_contact``)
_DENSE_MAX = 4096  # pairs of all the worlds in contact: up to this many the micro-steps take all pairs


def pedestrian_repulsion(pos: np.ndarray, others: np.ndarray, others_vel: np.ndarray, direction: np.ndarray,
                         not_self: np.ndarray) -> np.ndarray:
    """Sum over b of ``w f_ab``: ``pos (N, P, 2)`` the pedestrians pushed, ``others (N, Q, 2)`` and
    ``others_vel (N, Q, 2)`` the agents pushing (the pedestrians, and the robot when they see it),
    ``direction (N, P, 2)`` each one's desired direction; ``not_self (P, Q)`` float32, 0 where a is b, else 1."""
    return _repulsion(pos, others, others_vel, direction, not_self)[0]


def _repulsion(pos: np.ndarray, others: np.ndarray, others_vel: np.ndarray, direction: np.ndarray,
               not_self: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``pedestrian_repulsion`` and the least centre distance between two pedestrians of each world (N,) float32
    (the first P of the Q agents; within 1e-5 m)."""
    # x and y apart in (N, P, Q) float32 arrays (half the memory traffic of float64, and sqrt, unlike hypot, is
    # vectorised); Python-float constants keep them float32
    f32 = np.float32
    pos32 = pos.astype(f32)
    oth32 = pos32 if others is pos else others.astype(f32)
    vel32 = others_vel.astype(f32) * STRIDE_TIME_S
    sx, sy = vel32[:, None, :, 0], vel32[:, None, :, 1]  # (N, 1, Q): b's next step
    rx = pos32[..., 0, None] - oth32[:, None, :, 0]  # r = r_a - r_b
    ry = pos32[..., 1, None] - oth32[:, None, :, 1]
    nx, ny = rx - sx, ry - sy  # r - v_b dt_s
    is_self = 1.0 - not_self
    d = np.sqrt(rx * rx + ry * ry) + is_self  # 1 where a = b, whose force is zeroed below
    dn = np.sqrt(nx * nx + ny * ny) + is_self
    x = d + dn
    two_b = np.sqrt(np.maximum(x * x - (sx * sx + sy * sy), (2 * _B_MIN_M) ** 2))
    # grad_r b = x / (4 b) (r/|r| + r_next/|r_next|);  f = (V0/sigma) exp(-b/sigma) grad_r b = scale * u
    scale = np.exp(two_b * (-0.5 / SIGMA_M)) * x / two_b * not_self * (0.5 * V0_M2_S2 / SIGMA_M)
    inv_d, inv_dn = 1.0 / d, 1.0 / dn
    ux = rx * inv_d + nx * inv_dn
    uy = ry * inv_d + ny * inv_dn
    # b in view (weight 1) when the direction to b (-f) is within 100 degrees of a's desired direction, else 0.5
    dir32 = direction.astype(f32)
    toward = -(dir32[..., 0, None] * ux + dir32[..., 1, None] * uy)
    in_view = toward >= np.sqrt(ux * ux + uy * uy) * FOV_COS
    scale *= in_view * (1.0 - OUT_OF_VIEW_WEIGHT) + OUT_OF_VIEW_WEIGHT
    out = np.empty(pos.shape)
    out[..., 0] = (scale * ux).sum(axis=2)
    out[..., 1] = (scale * uy).sum(axis=2)
    p = pos.shape[1]
    least = (d[..., :p] + is_self[:, :p] * 1e3).min(axis=(1, 2))
    return out, least


def wall_repulsion(pos: np.ndarray, seg_a: np.ndarray, seg_d: np.ndarray, seg_dd: np.ndarray) -> np.ndarray:
    """Sum over segments of ``-grad U0 exp(-d/R)``: ``pos (N, P, 2)``, segments from ``seg_a (N, S, 2)`` along
    ``seg_d (N, S, 2)`` (end minus start), ``seg_dd (N, S)`` = |seg_d|^2."""
    return _wall_repulsion(pos, seg_a, seg_d, seg_dd)[0]


def _wall_repulsion(pos: np.ndarray, seg_a: np.ndarray, seg_d: np.ndarray, seg_dd: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``wall_repulsion`` and the least distance from a pedestrian to a segment in each world (N,)."""
    rel = pos[:, :, None, :] - seg_a[:, None, :, :]  # (N, P, S, 2)
    u = np.einsum("npsk,nsk->nps", rel, seg_d) / seg_dd[:, None, :]
    np.clip(u, 0.0, 1.0, out=u)
    away = rel - u[..., None] * seg_d[:, None, :, :]
    d = np.hypot(away[..., 0], away[..., 1])
    scale = (U0_M2_S2 / R_M) * np.exp(-d / R_M) / np.maximum(d, 1e-9)
    return np.einsum("nps,npsk->npk", scale, away), d.min(axis=(1, 2))


def body_contact(pos: np.ndarray, vel: np.ndarray, not_self: np.ndarray,
                 walls: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The contact accelerations ``(N, P)`` of Helbing, Farkas and Vicsek (2000), per unit mass (the module's
    docstring), as complex numbers x + iy: pedestrians ``pos``/``vel (N, P)`` complex against each other
    (``not_self (P, P)`` 0 where a is b) and against the ``walls`` (start, direction as complex ``(N, S)``,
    |direction|^2) when given. This is the contact force as first written (complex products, NumPy's pairwise
    sums), which the micro-steps use for crowds of up to ``_FIRST_FORM_MAX`` pedestrians (their numbers as
    before); larger crowds use ``_pedestrian_contact`` and ``_wall_contact``, the same force in a form whose
    numbers do not depend on how many worlds are stepped together."""
    r = pos[..., :, None] - pos[:, None, :]  # (N, P, P): r_a - r_b
    d = np.abs(r) + (1.0 - not_self)
    g = np.maximum(2 * RADIUS_M - d, 0.0) * not_self
    out = np.zeros(pos.shape, dtype=np.complex128)
    if g.any():
        n = r / d
        # the sliding (v_b - v_a) . t along t = i n, and the force n (k g + i kappa g slide)
        slide = ((vel[:, None, :] - vel[..., :, None]) * np.conj(n)).imag
        out += (n * (g * BODY_K + 1j * (np.minimum(g, FRICTION_OVERLAP_MAX_M) * FRICTION_KAPPA) * slide)).sum(axis=2)
    if walls is not None:
        seg_a, seg_d, seg_dd = walls
        rel = pos[:, :, None] - seg_a[:, None, :]  # (N, P, S)
        u = np.clip((rel * np.conj(seg_d[:, None, :])).real / seg_dd[:, None, :], 0.0, 1.0)
        away = rel - u * seg_d[:, None, :]
        dw = np.maximum(np.abs(away), 1e-9)
        gw = np.maximum(RADIUS_M - dw, 0.0)
        if gw.any():
            n = away / dw
            vt = (vel[..., None] * np.conj(n)).imag  # v_a . t, t = i n
            out += (n * (gw * BODY_K - 1j * (np.minimum(gw, FRICTION_OVERLAP_MAX_M) * FRICTION_KAPPA) * vt)).sum(
                axis=2)
    return out


def _contact_terms(r: np.ndarray, d: np.ndarray, g: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Each pair's contact term ``n (k g + i kappa min(g, cap) slide)``, ``n = r / d``, ``slide = (v_b - v_a) . t``
    (``dv`` = v_b - v_a), as complex numbers. Written with no product of two complex arrays (nor a complex
    division): NumPy rounds those otherwise in large arrays than in small ones, and a world's numbers must not
    depend on how many worlds are stepped with it; a complex times a real, or times i, rounds each part once."""
    n = r * (1.0 / d)
    slide = dv.imag * n.real - dv.real * n.imag  # Im(dv conj(n))
    rub = np.minimum(g, FRICTION_OVERLAP_MAX_M) * FRICTION_KAPPA * slide
    return n * (g * BODY_K) + (1j * n) * rub


def _pedestrian_contact(pos: np.ndarray, vel: np.ndarray, not_self: np.ndarray) -> np.ndarray:
    """``body_contact``'s term of the pedestrians over all pairs, each pedestrian's terms summed one after another
    in the order of the others (as ``_pair_contact`` sums them). ``not_self`` (P, P) 0 where a is b, else 1 (the
    diagonal, 1 m apart so, has no contact)."""
    r = pos[..., :, None] - pos[:, None, :]  # (N, P, P): r_a - r_b
    d = np.abs(r) + (1.0 - not_self)
    g = np.maximum(2 * RADIUS_M - d, 0.0)
    if not g.any():
        return np.zeros(pos.shape, dtype=np.complex128)
    # the sliding (v_b - v_a) . t along t = i n, and the force n (k g + i kappa g slide)
    term = _contact_terms(r, d, g, vel[:, None, :] - vel[..., :, None])
    return np.cumsum(term, axis=2)[..., -1]


def _wall_contact(pos: np.ndarray, vel: np.ndarray, walls: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """``body_contact``'s term of the walls (``pos``, ``vel`` (N, P) complex; the walls complex, as there), with
    no product of two complex arrays (``_contact_terms``); for crowds of more than ``_FIRST_FORM_MAX``."""
    seg_a, seg_d, seg_dd = walls
    rel = pos[:, :, None] - seg_a[:, None, :]  # (N, P, S)
    sd = seg_d[:, None, :]
    u = np.clip((rel.real * sd.real + rel.imag * sd.imag) / seg_dd[:, None, :], 0.0, 1.0)
    away = rel - u * sd
    dw = np.maximum(np.abs(away), 1e-9)
    gw = np.maximum(RADIUS_M - dw, 0.0)
    if not gw.any():
        return np.zeros(pos.shape, dtype=np.complex128)
    n = away * (1.0 / dw)
    v = vel[..., None]
    vt = v.imag * n.real - v.real * n.imag  # v_a . t, t = i n
    rub = np.minimum(gw, FRICTION_OVERLAP_MAX_M) * FRICTION_KAPPA * vt
    return (n * (gw * BODY_K) - (1j * n) * rub).sum(axis=2)


def _touching(p0: np.ndarray, p1: np.ndarray, walls: tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> np.ndarray:
    """Worlds ``(N,)`` where two pedestrians' bodies touch along their straight paths from ``p0`` to ``p1``
    (N, P, 2) (the closest approach of each pair over the sub-step), or a body touches a wall at either end."""
    r0x = p0[..., 0, None] - p0[:, None, :, 0]
    r0y = p0[..., 1, None] - p0[:, None, :, 1]
    dx = (p1[..., 0, None] - p1[:, None, :, 0]) - r0x
    dy = (p1[..., 1, None] - p1[:, None, :, 1]) - r0y
    u = np.clip(-(r0x * dx + r0y * dy) / np.maximum(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
    cx, cy = r0x + u * dx, r0y + u * dy
    near = cx * cx + cy * cy < (2 * RADIUS_M) ** 2
    p = p0.shape[1]
    near[:, np.arange(p), np.arange(p)] = False
    touch = near.any(axis=(1, 2))
    if walls is not None:
        seg_a, seg_d, seg_dd = walls
        for q in (p0, p1):
            rel = q[:, :, None, :] - seg_a[:, None, :, :]
            w = np.clip(np.einsum("npsk,nsk->nps", rel, seg_d) / seg_dd[:, None, :], 0.0, 1.0)
            away = rel - w[..., None] * seg_d[:, None, :, :]
            touch |= (np.hypot(away[..., 0], away[..., 1]) < RADIUS_M).any(axis=(1, 2))
    return touch


def _contact_neighbours(p: np.ndarray, vmax: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The pedestrians each one may touch within a sub-step of ``h``: those whose centre is nearer than two radii
    plus what the two can close, ``h (vmax_a + vmax_b)`` (the micro-steps cap every speed, so none moves farther),
    from positions ``p (K, P)`` complex and speed caps ``vmax (K, P)``. Returns their indices ``(K, P, M)`` in
    increasing order, M the most any one has, and 1.0 where a slot is padding (it then holds the pedestrian
    itself, whose contact term is zero as on the diagonal of the full pairwise arrays), else 0.0."""
    k, n = p.shape
    dist = np.abs(p[..., :, None] - p[:, None, :])
    near = dist < 2 * RADIUS_M + h * (vmax[..., :, None] + vmax[:, None, :]) + 1e-9
    near[:, np.arange(n), np.arange(n)] = False
    m = int(near.sum(axis=2).max())
    order = np.argsort(~near, axis=2, kind="stable")[..., :m]
    real = np.take_along_axis(near, order, axis=2)
    order = np.where(real, order, np.arange(n)[None, :, None])
    return order, (~real).astype(np.float64)


def _pair_contact(pos: np.ndarray, vel: np.ndarray, nbr: np.ndarray, pad: np.ndarray, rows: np.ndarray
                  ) -> np.ndarray:
    """``body_contact``'s pedestrian term over the neighbour lists of ``_contact_neighbours`` (each pair's term
    computed as there; the sum over a pedestrian's neighbours taken in order, so that padding adds exact zeros
    and a world's result does not depend on the others stepped with it)."""
    r = pos[..., :, None] - pos[rows, nbr]  # (K, P, M): r_a - r_b
    d = np.abs(r) + pad
    g = np.maximum(2 * RADIUS_M - d, 0.0)
    if not g.any():
        return np.zeros(pos.shape, dtype=np.complex128)
    return np.cumsum(_contact_terms(r, d, g, vel[rows, nbr] - vel[..., :, None]), axis=2)[..., -1]


def integrate(pos: np.ndarray, vel: np.ndarray, goal: np.ndarray, v0: np.ndarray, walking: np.ndarray,
              dt: float, substeps: int, walls: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
              robot_pos: np.ndarray | None = None, robot_vel: np.ndarray | None = None) -> None:
    """Advance ``pos`` and ``vel`` (N, P, 2) in place by ``dt`` in ``substeps`` sub-steps. ``goal (N, P, 2)``,
    ``v0 (N, P)`` desired speeds, ``walking (N, P)`` False for pedestrians standing at a final goal;
    ``walls`` = (start, direction, |direction|^2) of the segments or None; ``robot_pos``/``robot_vel (N, 2)``
    when the pedestrians see the robot (it is then one more agent that pushes them, as a pedestrian would; the
    body contact is between pedestrians and against walls only).

    The contact test of a sub-step (``_touching``) runs only in the worlds where two bodies were closer at its
    start than two radii plus what they can close in it (or a body that close to a wall). In crowds of more than
    ``_FIRST_FORM_MAX``, when many worlds are micro-stepped together, each pedestrian's contact is computed with
    the pedestrians it can reach in the sub-step (``_contact_neighbours``), not with all: the same forces, as every
    other pair's is zero (the module's docstring)."""
    n_ped = pos.shape[1]
    if n_ped == 0:
        return
    h = dt / substeps
    vmax = SPEED_CAP * v0
    not_self = 1.0 - np.eye(n_ped, n_ped if robot_pos is None else n_ped + 1, dtype=np.float32)
    not_self_peds = 1.0 - np.eye(n_ped)
    micro = max(1, int(np.ceil(h / CONTACT_STEP_S - 1e-9)))
    hc = h / micro
    desired_speed = (np.where(walking, v0, 0.0) / TAU_S)[..., None]
    contacts = n_ped >= 2 or walls is not None
    for _ in range(substeps):
        to_goal = goal - pos
        direction = to_goal / np.maximum(np.hypot(to_goal[..., 0], to_goal[..., 1]), 1e-9)[..., None]
        acc = desired_speed * direction - vel * (1.0 / TAU_S)
        if robot_pos is None:
            others, others_vel = pos, vel
        else:
            others = np.concatenate([pos, robot_pos[:, None, :]], axis=1)
            others_vel = np.concatenate([vel, robot_vel[:, None, :]], axis=1)
        push, least = _repulsion(pos, others, others_vel, direction, not_self)
        acc += push
        if walls is not None:
            push, least_wall = _wall_repulsion(pos, *walls)
            acc += push
        p0, v0_ = (pos.copy(), vel.copy()) if contacts else (pos, vel)
        vel += h * acc
        speed = np.hypot(vel[..., 0], vel[..., 1])
        vel *= np.minimum(1.0, vmax / np.maximum(speed, 1e-9))[..., None]
        pos += h * vel
        if not contacts:
            continue
        # a pair closes at most h (|v_a| + |v_b|) along the sub-step, a body nears a wall at most h |v_a|
        reach = h * np.minimum(speed, vmax).max(axis=1) + 1e-3
        maybe = least < 2 * (RADIUS_M + reach) if n_ped >= 2 else np.zeros(len(pos), dtype=bool)
        if walls is not None:
            maybe |= least_wall < RADIUS_M + reach
        if not maybe.any():
            continue
        idx = np.flatnonzero(maybe)
        w = None if walls is None else (walls[0][idx], walls[1][idx], walls[2][idx])
        touch = _touching(p0[idx], pos[idx], w)
        if not touch.any():
            continue
        # those worlds again from the sub-step's start, in micro-steps with the contact force
        idx = idx[touch]
        p = p0[idx, :, 0] + 1j * p0[idx, :, 1]  # complex x + iy: half the array operations
        v = v0_[idx, :, 0] + 1j * v0_[idx, :, 1]
        a = acc[idx, :, 0] + 1j * acc[idx, :, 1]
        cap = vmax[idx]
        w = None if walls is None else (walls[0][idx, :, 0] + 1j * walls[0][idx, :, 1],
                                        walls[1][idx, :, 0] + 1j * walls[1][idx, :, 1], walls[2][idx])
        # up to _FIRST_FORM_MAX pedestrians the contact force as first written; more: each one's terms summed in
        # order, over the pedestrians it can reach in the sub-step (``_contact_neighbours``) where many worlds
        # step together, else over all (the same numbers)
        first = n_ped <= _FIRST_FORM_MAX
        lists = not first and len(idx) * n_ped * n_ped > _DENSE_MAX
        if lists:
            nbr, pad = _contact_neighbours(p, cap, h)
            rows = np.arange(len(idx))[:, None, None]
        for _ in range(micro):
            if first:
                f = body_contact(p, v, not_self_peds, w)
            else:
                if not lists:
                    f = _pedestrian_contact(p, v, not_self_peds)
                elif nbr.shape[2]:
                    f = _pair_contact(p, v, nbr, pad, rows)
                else:
                    f = np.zeros(p.shape, dtype=np.complex128)
                if w is not None:
                    f += _wall_contact(p, v, w)
            v += hc * (a + f)
            v *= np.minimum(1.0, cap / np.maximum(np.abs(v), 1e-9))
            p += hc * v
        pos[idx, :, 0], pos[idx, :, 1] = p.real, p.imag
        vel[idx, :, 0], vel[idx, :, 1] = v.real, v.imag

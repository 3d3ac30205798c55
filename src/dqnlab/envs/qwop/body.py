"""The QWOP runner in Box2D: a track, 12 boxes, 11 revolute joints, and the keys -> motors logic (the game's values).

The physics runs in the game's own frame: x to the right, **y down**, gravity (0, +10), so every constant below
(positions, angles, joint limits, motor speeds) is the measured value unchanged. 1 unit = 0.1 m. The standing
pose, joint anchors and reference angles are the values of the game's code (as its re-creations give them); the
runner starts in the game's own pose, mid-stride with its feet about 0.22 units above the track, and drops onto it
from the first action, as in the game (dqnlab's first start, ``standing_pose``, is an option).

Joints are built as (child, parent): Box2D's joint angle is ``parent.angle - child.angle - reference``, which is
the sign convention of the game's joint limits and key speeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import Box2D
import numpy as np

TIMESTEP = 0.04  # seconds of physics per world step
GAME_CLOCK_STEP = 1.0 / 30.0  # the game's clock counts 1/30 s a physics step: game time = physics time / 1.2
VEL_ITERS, POS_ITERS = 5, 5
GRAVITY = 10.0
TRACK_Y = 9.14275  # the track's top surface (y down): the game's track body at 10.74275 minus its half-height 1.6
TRACK_FRICTION = 0.2
# The track's (friction, restitution): the HTML5 game's, and the 2008 Flash game's (the one study 001 played).
TRACKS = {"html5": (TRACK_FRICTION, 0.0), "flash": (1.0, 0.2)}
UNITS_PER_METRE = 10.0
FINISH_X = 1000.0  # 100 m
HEAD_TORQUE_GAIN, HEAD_TORQUE_OFFSET = -4.0, 0.2


@dataclass(frozen=True)
class Part:
    name: str
    pos: tuple[float, float]
    angle: float
    half: tuple[float, float]  # half-width (local x), half-height (local y)
    friction: float = 0.2
    density: float = 1.0


# The 12 parts, in the order of the state observation. Positions and angles: the game's standing pose (the
# runner starts from STANDING_POSES below, derived from it).
PARTS: tuple[Part, ...] = (
    Part("torso", (2.5111726226000157, -1.8709517533957938), -1.2514497119301329, (3.275, 1.425)),
    Part("head", (3.888130278719558, -5.621802929095265), 0.06448415835225099, (1.075, 1.325)),
    Part("left_thigh", (2.5648987628203876, 1.648090668682522), -2.0177234426823394, (2.525, 1.0)),
    Part("right_thigh", (1.6120186135678773, 2.0615320561881516), 1.4849422964528027, (2.65, 1.0)),
    Part("left_calf", (3.12585731974087, 5.525511655361298), -1.5903971528225265, (2.5, 0.75)),
    Part("right_calf", (-0.07253905736790486, 5.347881871063159), -0.7588859967104447, (2.5, 0.75)),
    Part("left_foot", (3.926921842806667, 8.08884032049622), 0.12027524643408766, (1.35, 0.675), 1.5, 3.0),
    Part("right_foot", (-1.1254742643908706, 7.567193169625567), 0.5897605418219602, (1.35, 0.725), 1.5, 3.0),
    Part("left_arm", (4.417861014480877, -2.806563606410589), 0.9040095895272826, (1.85, 0.625)),
    Part("right_arm", (1.1812303663272852, -3.5000256518601014), -0.5222217404634386, (1.95, 0.75)),
    Part("left_forearm", (5.830008603424893, -2.8733539631159584), -1.2049772618421237, (1.75, 0.55)),
    Part("right_forearm", (0.4078206420797428, -1.0599953233084172), -1.7553358283857299, (2.225, 0.675)),
)
PART_INDEX = {p.name: i for i, p in enumerate(PARTS)}
# Parts whose touching the track is a fall: the game's rule (head and arms), and the stricter rule that adds the
# torso (001's "any section of the upper torso").
FALL_PARTS = ("head", "left_arm", "right_arm", "left_forearm", "right_forearm")
FALL_RULES = {"game": FALL_PARTS, "torso": (*FALL_PARTS, "torso")}
FEET = ("left_foot", "right_foot")


@dataclass(frozen=True)
class Joint:
    name: str
    child: str
    parent: str
    anchor: tuple[float, float]  # the child's anchor, a world point in the game's standing pose
    reference: float
    limits: tuple[float, float]
    max_torque: float = 0.0  # 0: passive (no motor)
    parent_anchor: tuple[float, float] = (0.0, 0.0)  # the parent's anchor: the game gives each body its own


JOINTS: tuple[Joint, ...] = (
    Joint("neck", "head", "torso", (3.5885141908253755, -4.526224223627244), -1.308996406363529, (-0.5, 0.0),
          parent_anchor=(3.588733341630704, -4.526434658500262)),
    Joint("right_shoulder", "right_arm", "torso", (2.228476821818547, -4.086468732185028), -0.7853907065463961,
          (-0.5, 1.5), 1000.0, (2.228929993886102, -4.08707555939957)),
    Joint("left_shoulder", "left_arm", "torso", (3.6241979856895377, -3.5334881618011442), -2.09438311816829,
          (-2.0, 0.0), 1000.0, (3.6241778782207157, -3.533950434531982)),
    Joint("left_hip", "left_thigh", "torso", (2.0030339754142847, 0.23737160622781284), 0.7258477508944043,
          (-1.5, 0.5), 6000.0, (2.003367181376716, 0.23802590387419476)),
    Joint("right_hip", "right_thigh", "torso", (1.2475900729227194, -0.011046642863645761), -2.719359381718199,
          (-1.3, 0.7), 6000.0, (1.2470052823973599, -0.011635347168778898)),
    Joint("left_elbow", "left_forearm", "left_arm", (5.525375332758792, -1.63856204930891), 2.09438311816829,
          (-0.1, 0.5), parent_anchor=(5.52537532948459, -1.6385620366077662)),
    Joint("right_elbow", "right_forearm", "right_arm", (-0.006090859076100963, -2.8004758838752157),
          1.2968199012274688, (-0.1, 0.5), parent_anchor=(-0.0060908611708438976, -2.8004758929205846)),
    Joint("left_knee", "left_calf", "left_thigh", (3.384323411985692, 3.5168931240916876), -0.3953113764119829,
          (-1.6, 0.0), 3000.0, (3.3844684376952108, 3.5174122997898016)),
    Joint("right_knee", "right_calf", "right_thigh", (1.4982369235492752, 4.175600306005656), 2.2893406247158676,
          (-1.3, 0.3), 3000.0, (1.4982043532615996, 4.17493520671361)),
    Joint("left_ankle", "left_foot", "left_calf", (3.312322507818897, 7.947704853895541), -1.7244327585010226,
          (-0.5, 0.5), parent_anchor=(3.3123224825088817, 7.947704836256229)),
    Joint("right_ankle", "right_foot", "right_calf", (-1.6562855402197227, 6.961551452557676),
          -1.5708045825942758, (-0.5, 0.5), parent_anchor=(-1.655726670462596, 6.961493826969391)),
)

# dqnlab's first start (env option start="blended"): the game's stance with each leg turned STRIDE_BLEND of the
# way toward where the other leg stands (a narrower stride, still one thigh forward and one back), then lowered so
# that the feet keep the game's clearance above the track; the joints keep one anchor each. From it, holding Q+P
# lands a lunge that stays up and holding no keys falls within a few seconds: the reverse of the game, whose
# exact stance stands with no keys and falls back with Q+P.
STRIDE_BLEND = 0.4
LEGS = {side: ((f"{side}_hip", f"{side}_thigh", f"{side}_knee"), (f"{side}_knee", f"{side}_calf", f"{side}_ankle"),
               (f"{side}_ankle", f"{side}_foot", None)) for side in ("left", "right")}


def _rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _lowest_y(poses: dict[str, tuple[float, float, float]]) -> float:
    return max(y + abs(np.sin(a)) * PARTS[PART_INDEX[n]].half[0] + abs(np.cos(a)) * PARTS[PART_INDEX[n]].half[1]
               for n, (_, y, a) in poses.items())


def standing_pose(blend: float = STRIDE_BLEND) -> tuple[np.ndarray, np.ndarray]:
    """(12, 3) x, y, angle of the parts and (11, 2) world anchors of the joints in the standing pose: the legs
    turned ``blend`` of the way toward each other's direction (0: the game's stance), the joint angles kept
    inside their limits, the whole body lowered to the game's foot clearance."""
    game = {p.name: (p.pos[0], p.pos[1], p.angle) for p in PARTS}
    joints = {j.name: j for j in JOINTS}

    def local(part: str, point: tuple[float, float]) -> np.ndarray:
        x, y, a = game[part]
        return _rot(a).T @ (np.asarray(point) - np.array([x, y]))

    anchors = {j.name: (local(j.child, j.anchor), local(j.parent, j.anchor)) for j in JOINTS}

    def segment(side: str, k: int) -> np.ndarray:  # the leg segment's vector: joint in -> joint out (or centre)
        j_in, part, j_out = LEGS[side][k]
        end = anchors[j_out][1] if j_out else np.zeros(2)
        return _rot(game[part][2]) @ (end - anchors[j_in][0])

    target = dict(game)
    for side, other in (("left", "right"), ("right", "left")):
        for k in range(3):
            part = LEGS[side][k][1]
            a, b = segment(side, k), segment(other, k)
            turn = (np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0]) + np.pi) % (2 * np.pi) - np.pi
            target[part] = (0.0, 0.0, game[part][2] + blend * turn)
    pose = dict(game)
    for side in ("left", "right"):  # forward kinematics down each leg, from the torso
        for j_in, part, _ in LEGS[side]:
            j = joints[j_in]
            px, py, pa = pose[j.parent]
            lo, hi = j.limits
            angle = float(np.clip(pa - target[part][2] - j.reference, lo + 0.02, hi - 0.02))
            a = pa - j.reference - angle
            world = np.array([px, py]) + _rot(pa) @ anchors[j_in][1]
            x, y = world - _rot(a) @ anchors[j_in][0]
            pose[part] = (float(x), float(y), float(a))
    dy = _lowest_y(game) - _lowest_y(pose)
    poses = np.array([(pose[p.name][0], pose[p.name][1] + dy, pose[p.name][2]) for p in PARTS])
    world_anchors = np.array([poses[PART_INDEX[j.parent], :2] + _rot(poses[PART_INDEX[j.parent], 2])
                              @ anchors[j.name][1] for j in JOINTS])
    return poses, world_anchors


STANDING_POSES, STANDING_ANCHORS = standing_pose()

# Keys -> motor speeds (the game's). Q/W: hips and shoulders; O/P: knees and hip limits.
HIP_SPEED, SHOULDER_SPEED, KNEE_SPEED = 2.5, 2.0, 2.5
O_HIP_LIMITS = {"left_hip": (-1.0, 1.0), "right_hip": (-1.3, 0.7)}
P_HIP_LIMITS = {"left_hip": (-1.5, 0.5), "right_hip": (-0.8, 1.2)}

# Action i holds the keys of 001's letter number i: bit 3 = Q, bit 2 = W, bit 1 = O, bit 0 = P
# (A = none, B = P, C = O, D = O+P, E = W, ..., I = Q, J = Q+P, ..., P = all four).
KEYS = "QWOP"
ACTION_KEYS: np.ndarray = np.array([[(i >> 3) & 1, (i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(16)],
                                   dtype=bool)
LETTERS = "ABCDEFGHIJKLMNOP"
# The 9 combinations that differ (Q wins over W, O over P): the first letter of each, in 001's order.
DISTINCT_ACTIONS: tuple[int, ...] = (0, 1, 2, 4, 5, 6, 8, 9, 10)  # A B C E F G I J K


def action_name(i: int) -> str:
    """001's letter and the keys held, e.g. ``"J (Q+P)"``."""
    keys = "+".join(k for k, on in zip(KEYS, ACTION_KEYS[i], strict=True) if on) or "none"
    return f"{LETTERS[i]} ({keys})"


# The game's 50 m hurdle (game units, y down, as the re-creations built from the game's code give it): a bar
# standing on a base, joined by a free hinge, both at rest until the runner touches the bar. Only the bar touches
# the runner; the base touches only the track. Touching the hurdle is never a fall.
HURDLE_BASE = ((500.0, 8.775), (1.675, 0.3))  # centre, half-size (67 x 12 px at 20 px a unit)
HURDLE_BAR = ((500.865, 5.0575), (0.5375, 3.65))  # centre, half-size (21.5 x 146 px): its top 0.77 m up
HURDLE_HINGE = ((0.18, 3.73), (1.045, 0.0125))  # the hinge in the bar's and the base's own frames
HURDLES = ("game", "static", "none")
# Collision categories: the track, the runner's parts (never each other), the hurdle.
_TRACK, _PART, _HURDLE = 0x0001, 0x0002, 0x0004

# The order the game creates its bodies and joints in (Box2D's solver visits them in that order).
GAME_BODY_ORDER = ("torso", "head", "left_arm", "right_arm", "left_forearm", "right_forearm", "left_thigh",
                   "right_thigh", "left_calf", "right_calf", "left_foot", "right_foot")
GAME_JOINT_ORDER = ("neck", "right_shoulder", "left_shoulder", "right_elbow", "left_elbow", "right_hip", "left_hip",
                    "right_knee", "left_knee", "right_ankle", "left_ankle")
STARTS = ("game", "blended")


class _Contacts(Box2D.b2ContactListener):
    """Counts, per part, the contacts with the track that are touching (parts never touch each other; a part
    touching the hurdle is not counted)."""

    def __init__(self, n: int):
        super().__init__()
        self.touching = [0] * n
        self.fell_flags = [False] * n

    def _part(self, contact: Box2D.b2Contact) -> int | None:
        a, b = contact.fixtureA.body.userData, contact.fixtureB.body.userData
        if a == "track":
            return b if isinstance(b, int) else None
        if b == "track":
            return a if isinstance(a, int) else None
        return None

    def BeginContact(self, contact: Box2D.b2Contact) -> None:  # noqa: N802 - Box2D's name
        i = self._part(contact)
        if i is not None:
            self.touching[i] += 1
            self.fell_flags[i] = True

    def EndContact(self, contact: Box2D.b2Contact) -> None:  # noqa: N802 - Box2D's name
        i = self._part(contact)
        if i is not None:
            self.touching[i] = max(0, self.touching[i] - 1)


def _fixture(half: tuple[float, float], category: int, mask: int, friction: float = 0.2,
             density: float = 1.0, restitution: float = 0.0) -> Box2D.b2FixtureDef:
    return Box2D.b2FixtureDef(shape=Box2D.b2PolygonShape(box=half), friction=friction, density=density,
                              restitution=restitution,
                              filter=Box2D.b2Filter(groupIndex=0, categoryBits=category, maskBits=mask))


class Runner:
    """One world: the track, the hurdle and the runner in its standing pose. ``step()`` runs one physics step.

    ``start="game"``: the game's own pose, exactly (its positions, angles and each body's own joint anchors,
    created in the game's order); ``"blended"``: dqnlab's first start, the legs turned ``STRIDE_BLEND`` toward
    each other (``standing_pose``). ``hurdle``: ``"game"`` (two bodies on a hinge, knocked over by the runner),
    ``"static"`` (the bar fixed to the track) or ``"none"``. ``track``: a key of ``TRACKS``."""

    def __init__(self, init_angular_noise: np.ndarray | None = None, start: str = "game", hurdle: str = "game",
                 track: str = "html5"):
        self.world = Box2D.b2World(gravity=(0.0, GRAVITY), doSleep=False)
        self.contacts = _Contacts(len(PARTS))
        self.world.contactListener = self.contacts
        self.track = self.world.CreateStaticBody(
            position=(500.0, TRACK_Y + 50.0),
            fixtures=_fixture((700.0, 50.0), _TRACK, 0xFFFF, friction=TRACKS[track][0],
                              restitution=TRACKS[track][1]),
        )
        self.track.userData = "track"
        self.hurdle: list[Box2D.b2Body] = self._hurdle(hurdle)
        game = start == "game"
        if game:
            poses = np.array([(*p.pos, p.angle) for p in PARTS])
            order = [PART_INDEX[n] for n in GAME_BODY_ORDER]
        else:
            poses, order = STANDING_POSES, list(range(len(PARTS)))
        bodies: dict[int, Box2D.b2Body] = {}
        for i in order:
            p = PARTS[i]
            x, y, angle = poses[i]
            body = self.world.CreateDynamicBody(position=(float(x), float(y)), angle=float(angle),
                                                fixtures=_fixture(p.half, _PART, 0xFFFF & ~_PART, p.friction,
                                                                  p.density))
            body.userData = i
            if init_angular_noise is not None:
                body.angularVelocity = float(init_angular_noise[i])
            bodies[i] = body
        self.bodies: list[Box2D.b2Body] = [bodies[i] for i in range(len(PARTS))]
        self.joints: dict[str, Box2D.b2RevoluteJoint] = {}
        by_name = {j.name: k for k, j in enumerate(JOINTS)}
        for k in ([by_name[n] for n in GAME_JOINT_ORDER] if game else range(len(JOINTS))):
            j = JOINTS[k]
            child, parent = self.bodies[PART_INDEX[j.child]], self.bodies[PART_INDEX[j.parent]]
            if game:
                child_anchor, parent_anchor = j.anchor, j.parent_anchor
            else:
                child_anchor = parent_anchor = (float(STANDING_ANCHORS[k][0]), float(STANDING_ANCHORS[k][1]))
            jd = Box2D.b2RevoluteJointDef()
            jd.bodyA, jd.bodyB = child, parent
            jd.localAnchorA = child.GetLocalPoint(child_anchor)
            jd.localAnchorB = parent.GetLocalPoint(parent_anchor)
            jd.referenceAngle = j.reference
            jd.enableLimit = True
            jd.lowerAngle, jd.upperAngle = j.limits
            jd.enableMotor = j.max_torque > 0
            jd.maxMotorTorque = j.max_torque
            jd.motorSpeed = 0.0
            self.joints[j.name] = self.world.CreateJoint(jd)
        self.head = self.bodies[PART_INDEX["head"]]
        self.torso = self.bodies[PART_INDEX["torso"]]
        self._hips = (self.joints["left_hip"], self.joints["right_hip"])
        self._shoulders = (self.joints["left_shoulder"], self.joints["right_shoulder"])
        self._knees = (self.joints["left_knee"], self.joints["right_knee"])
        self._keys: tuple[bool, bool, bool, bool] | None = None
        self.steps = 0

    def _hurdle(self, kind: str) -> list[Box2D.b2Body]:
        """The hurdle's bodies (the bar first), none for ``"none"``."""
        if kind == "none":
            return []
        (bar_xy, bar_half), (base_xy, base_half) = HURDLE_BAR, HURDLE_BASE
        bar_fixture = _fixture(bar_half, _HURDLE, 0xFFFF & ~_HURDLE)  # the track and the runner
        if kind == "static":
            bar = self.world.CreateStaticBody(position=bar_xy, fixtures=bar_fixture)
            bar.userData = "hurdle"
            return [bar]
        base = self.world.CreateDynamicBody(position=base_xy, fixtures=_fixture(base_half, _HURDLE, _TRACK),
                                            awake=False)
        bar = self.world.CreateDynamicBody(position=bar_xy, fixtures=bar_fixture, awake=False)
        bar.userData = base.userData = "hurdle"
        jd = Box2D.b2RevoluteJointDef()
        jd.bodyA, jd.bodyB = bar, base
        jd.localAnchorA, jd.localAnchorB = HURDLE_HINGE
        self.world.CreateJoint(jd)
        return [bar, base]

    def set_keys(self, q: bool, w: bool, o: bool, p: bool) -> None:
        """Motor speeds and hip limits for the keys held. Q wins over W and O over P. With neither O nor P, the
        knees brake and the hip limits stay what the last O or P set (as in the game)."""
        keys = (q, w, o, p)
        if keys == self._keys:
            return
        self._keys = keys
        (lhip, rhip), (lsh, rsh), (lknee, rknee) = self._hips, self._shoulders, self._knees
        s = 1.0 if q else (-1.0 if w else 0.0)
        rhip.motorSpeed, lhip.motorSpeed = s * HIP_SPEED, -s * HIP_SPEED
        rsh.motorSpeed, lsh.motorSpeed = -s * SHOULDER_SPEED, s * SHOULDER_SPEED
        k = 1.0 if o else (-1.0 if p else 0.0)
        rknee.motorSpeed, lknee.motorSpeed = k * KNEE_SPEED, -k * KNEE_SPEED
        if o or p:
            limits = O_HIP_LIMITS if o else P_HIP_LIMITS
            lhip.SetLimits(*limits["left_hip"])
            rhip.SetLimits(*limits["right_hip"])

    def step(self) -> None:
        """One physics step of 0.04 s with the keys last set, the head kept up by its small torque."""
        head = self.head
        head.ApplyTorque(HEAD_TORQUE_GAIN * (head.angle + HEAD_TORQUE_OFFSET), True)
        self.world.Step(TIMESTEP, VEL_ITERS, POS_ITERS)
        self.steps += 1

    def settle(self, steps: int) -> None:
        """Let the standing runner drop onto the track with no keys held (not counted in the race time)."""
        self.set_keys(False, False, False, False)
        for _ in range(steps):
            self.step()
        self.steps = 0
        self.contacts.fell_flags = [False] * len(PARTS)

    def state(self) -> np.ndarray:
        """(12, 6) float64: x, y, angle, vx, vy, angular velocity per part, in the physics frame (y down)."""
        out = np.empty((len(self.bodies), 6))
        for i, b in enumerate(self.bodies):
            (x, y), (vx, vy) = b.position, b.linearVelocity
            out[i] = (x, y, b.angle, vx, vy, b.angularVelocity)
        return out

    def poses(self) -> np.ndarray:
        """(12, 3) float64: x, y, angle per part (what the renderer needs)."""
        out = np.empty((len(self.bodies), 3))
        for i, b in enumerate(self.bodies):
            x, y = b.position
            out[i] = (x, y, b.angle)
        return out

    def hurdle_boxes(self) -> np.ndarray:
        """(n, 5) float64: x, y, angle, half-width, half-height of the hurdle's bodies (none without one)."""
        halves = (HURDLE_BAR[1], HURDLE_BASE[1])
        return np.array([(*b.position, b.angle, *h) for b, h in zip(self.hurdle, halves, strict=False)],
                        dtype=np.float64).reshape(-1, 5)

    def hip_centre(self) -> tuple[float, float]:
        """The midpoint of the two hip joints (the centre of 001's crop)."""
        (ax, ay), (bx, by) = self._hips[0].anchorA, self._hips[1].anchorA
        return 0.5 * (ax + bx), 0.5 * (ay + by)

    def destroy(self) -> None:
        self.world.contactListener = None
        for body in self.bodies:
            self.world.DestroyBody(body)
        for body in self.hurdle:
            self.world.DestroyBody(body)
        self.world.DestroyBody(self.track)
        self.bodies, self.hurdle = [], []

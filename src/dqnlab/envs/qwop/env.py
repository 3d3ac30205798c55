"""``dqnlab/QWOP-v0``: a QWOP-like ragdoll sprinter on a 100 m track, in Box2D, built to the game's values.

## Description

A 2D runner of 12 boxes and 11 revolute joints (the game's measured sizes, masses, limits, motor speeds and
torques) on a flat track, driven by the four keys of Bennett Foddy's QWOP: Q and W swing the thighs (and arms)
as an antagonistic pair, O and P the calves. The goal is to cover 100 m without falling. Physics: Box2D, gravity
10, a fixed step of 0.04 s with 5 velocity and 5 position iterations, 1 unit = 0.1 m. The physics runs in the
game's frame (y down); observations report heights and vertical speeds upward. Deterministic: the same seed and
actions give the same trajectory. By default it plays as the game does (measured against re-creations built from
the game's code): from the game's start, holding no keys stands, holding Q+P (001's action J) falls back within
about 2 s of the game's clock, random keys fall within a few seconds.

## Action Space

``Discrete(16)`` (default): action ``i`` holds the keys of 001's letter number ``i``, bits (Q, W, O, P) of
``i`` - A = 0 none, B = 1 P, C = 2 O, D = 3 O+P, E = 4 W, F = 5 W+P, G = 6 W+O, H = 7 W+O+P, I = 8 Q,
J = 9 Q+P, K = 10 Q+O, L = 11 Q+O+P, M = 12 Q+W, N = 13 Q+W+P, O = 14 Q+W+O, P = 15 all four. Q wins over W
and O over P, so only 9 differ: ``num_actions=9`` keeps those, the first letter of each, in 001's order:
0 A, 1 B (P), 2 C (O), 3 E (W), 4 F (W+P), 5 G (W+O), 6 I (Q), 7 J (Q+P), 8 K (Q+O). An action holds for
``frame_skip`` physics steps (default 2, 0.08 s); ``keys="held"`` (default) holds its keys through them,
``keys="tapped"`` presses them for the first ``tap_steps`` physics steps (default 1, at most ``frame_skip``) and
releases them for the rest, as a script that taps keys would (``tap_steps = frame_skip`` is the same as held).
Keys act as in the game: Q sets the right hip motor to +2.5 rad/s, the left to -2.5 and the shoulders to -2 / +2,
W the mirror, neither 0 (the motors brake); O sets the knees to +2.5 / -2.5 and the hip limits to L -1..1,
R -1.3..0.7, P the mirror with L -1.5..0.5, R -0.8..1.2, neither stops the knees and keeps the hip limits the last
O or P set (as the game does).

## Observation Space

``obs_type="state"`` (default): ``Box(64,)`` float32. For each of the 12 parts in the order torso, head,
left/right thigh, calf, foot, upper arm, forearm: x, height, angle, vx, vy, then the 4 keys (Q, W, O, P) of
the previous action (0 or 1; all 0 after reset); values clipped to +-100. x is relative to the torso in
metres, except the torso's own, which is its distance along the race in hundreds of metres (x / 1000 units);
height is metres above the track; angle is the part's angle (counter-clockwise, y up), wrapped to (-pi, pi]
and divided by pi; vx, vy in m/s (vy upward). (No angular velocities: these five per part are the state.)

``obs_type="pixels"``: uint8 frames drawn straight into a NumPy array (no window, no display), ``pixel_size``
(default 84x84, an int or (height, width)). ``pixel_color="grey"`` (default) gives ``(H, W)``, ``"rgb"``
``(3, H, W)`` (channels first, as dqnlab's CNN and frame stacking take them). ``pixel_view="full"`` (default):
4 m of the track, following the torso, the track near the bottom; ``"crop"``: 001's small window on the lower
torso and thighs, 1.2 m wide, centred on the hips and following them. Faint lines every metre (stronger every
10 m, red at 100 m) show the runner's speed in either view.

## Rewards

``reward_type="distance"`` (default, the wish of 001): per action, the torso's forward speed in m/s over the
action (metres gained / 0.04 s per physics step), minus ``step_cost`` (0.01), plus ``finish_bonus`` (100) on
reaching 100 m, minus ``fall_penalty`` (20) on a fall. 1,000 actions of standing still cost 10, less than a
fall. ``"survive"`` (001): 1 for every action after which the runner has not fallen (0 on the falling action).

## Starting State

``start="game"`` (default): the game's own standing pose, exactly (its positions and angles, each body's own
joint anchors, the bodies and joints created in the game's order), mid-stride, the feet about 0.22 units above
the track, all velocities zero; the first action starts the race, and the runner drops onto the track during it,
as in the game. ``start="blended"``: dqnlab's first start, the game's pose with each leg turned 40% of the way
toward the other's direction, then let settle for 10 physics steps with no keys (from it, Q+P lands a lunge that
stays up and no keys falls within a few seconds, the reverse of the game). ``settle_steps`` (None: 0 for the
game's start, 10 for the blended one) physics steps with no keys run before the first action, not counted in the
race time. The start is the same every episode unless ``reset_noise`` > 0: then every part's angular velocity
starts uniform in +-reset_noise rad/s, drawn from the env's seeded ``np_random``.

The track has the game's hurdle at 50 m (``hurdle="game"``, default): a bar 0.77 m tall on a base, joined by a
free hinge, at rest until the runner touches the bar, which it can knock over; touching it is not a fall.
``hurdle="static"`` fixes the bar to the track (a wall to clear), ``"none"`` removes it. ``track="html5"``
(default): the HTML5 game's track, friction 0.2, no bounce; ``"flash"``: the 2008 Flash game's (the one study
001 played), friction 1.0 and restitution 0.2.

## Episode End

Terminated with a fall when the head, an upper arm or a forearm touches the track (``fall_rule="game"``, the
default, the game's rule), or also the torso (``fall_rule="torso"``: 001's "any section of the upper torso");
terminated with success when a foot touches the track past 100 m (x 1000 units). Truncated after ``time_limit``
actions (default 1000; ``None`` for none). The episode stops on the physics step where it ends, even within a
frame skip.

## Arguments

``gymnasium.make("dqnlab/QWOP-v0", obs_type="state", pixel_color="grey", pixel_view="full", pixel_size=84,
reward_type="distance", frame_skip=2, num_actions=16, fall_rule="game", start="game", hurdle="game",
track="html5", keys="held", tap_steps=1, time_limit=1000, step_cost=0.01, finish_bonus=100.0, fall_penalty=20.0,
settle_steps=None, reset_noise=0.0, render_mode=None, render_size=(400, 640))``. dqnlab's first environment:
``start="blended", fall_rule="torso", hurdle="none"``. ``render_mode="rgb_array"`` returns a ``render_size``
RGB frame of the full view; ``"human"`` shows it in a pygame window (pygame imported only then) with the distance
and the game's clock.

``info``: ``distance`` (the torso's x in metres, the game's score), ``time`` (race time in physics seconds,
0.04 s a physics step), ``game_time`` (the race time on the game's clock, which counts 1/30 s a physics step:
physics time / 1.2; the human record of 45.53 s is on this clock), ``fell``, ``finished``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from dqnlab.envs import checks
from dqnlab.envs.qwop import body as qb
from dqnlab.envs.qwop.render import Rasteriser, crop_view, full_view

_STATE_DIM = len(qb.PARTS) * 5 + 4
_STATE_BOUND = 100.0  # state values are clipped to +-100 (metres, m/s: never reached while the runner is whole)


def _choice(value: Any, name: str, allowed: tuple[Any, ...]) -> Any:
    if not any(value is a or (type(value) is type(a) and value == a) for a in allowed):
        raise ValueError(f"{name} = {value!r}: allowed are {', '.join(map(repr, allowed))}")
    return value


class QWOPEnv(gym.Env):
    """The QWOP runner as a Gymnasium environment (see the module's docstring)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 12.5}

    def __init__(
        self,
        obs_type: str = "state",
        pixel_color: str = "grey",
        pixel_view: str = "full",
        pixel_size: int | tuple[int, int] = 84,
        reward_type: str = "distance",
        frame_skip: int = 2,
        num_actions: int = 16,
        fall_rule: str = "game",
        start: str = "game",
        hurdle: str = "game",
        track: str = "html5",
        keys: str = "held",
        tap_steps: int = 1,
        time_limit: int | None = 1000,
        step_cost: float = 0.01,
        finish_bonus: float = 100.0,
        fall_penalty: float = 20.0,
        settle_steps: int | None = None,
        reset_noise: float = 0.0,
        render_mode: str | None = None,
        render_size: int | tuple[int, int] = (400, 640),
    ):
        self.obs_type = _choice(obs_type, "obs_type", ("state", "pixels"))
        self.pixel_color = _choice(pixel_color, "pixel_color", ("grey", "rgb"))
        self.pixel_view = _choice(pixel_view, "pixel_view", ("full", "crop"))
        self.pixel_size = checks.size("pixel_size", pixel_size, 8)
        self.reward_type = _choice(reward_type, "reward_type", ("distance", "survive"))
        self.num_actions = checks.integer("num_actions", num_actions)
        _choice(self.num_actions, "num_actions", (16, 9))
        self.render_mode = _choice(render_mode, "render_mode", (None, *self.metadata["render_modes"]))
        self.frame_skip = checks.integer("frame_skip", frame_skip, 1)
        if time_limit is not None:
            try:
                checks.integer("time_limit", time_limit, 1)
            except ValueError as err:
                raise ValueError(f"{err}, or None for no limit") from None
        self.time_limit = None if time_limit is None else int(time_limit)
        self.fall_rule = _choice(fall_rule, "fall_rule", tuple(qb.FALL_RULES))
        self.start = _choice(start, "start", qb.STARTS)
        self.hurdle = _choice(hurdle, "hurdle", qb.HURDLES)
        self.track = _choice(track, "track", tuple(qb.TRACKS))
        self.keys = _choice(keys, "keys", ("held", "tapped"))
        self.tap_steps = checks.integer("tap_steps", tap_steps, 1, self.frame_skip)
        self.step_cost = checks.real("step_cost", step_cost)
        self.finish_bonus = checks.real("finish_bonus", finish_bonus)
        self.fall_penalty = checks.real("fall_penalty", fall_penalty)
        if settle_steps is None:
            settle_steps = 10 if self.start == "blended" else 0
        self.settle_steps = checks.integer("settle_steps", settle_steps, 0)
        self.reset_noise = checks.real("reset_noise", reset_noise, 0.0)
        self.render_size = checks.size("render_size", render_size, 8)
        self.metadata = {**self.metadata, "render_fps": 1.0 / (qb.TIMESTEP * self.frame_skip)}

        self.action_space = spaces.Discrete(self.num_actions)
        full = np.arange(16) if self.num_actions == 16 else np.array(qb.DISTINCT_ACTIONS)
        self._action_keys = qb.ACTION_KEYS[full]
        self._action_tuples = [tuple(bool(k) for k in keys) for keys in self._action_keys]
        if self.obs_type == "state":
            self.observation_space = spaces.Box(-_STATE_BOUND, _STATE_BOUND, shape=(_STATE_DIM,), dtype=np.float32)
        else:
            h, w = self.pixel_size
            shape = (h, w) if self.pixel_color == "grey" else (3, h, w)
            self.observation_space = spaces.Box(0, 255, shape=shape, dtype=np.uint8)
            self._pixels = Rasteriser(self.pixel_size)
        self._fall_parts = [qb.PART_INDEX[n] for n in qb.FALL_RULES[self.fall_rule]]
        self._release = self.tap_steps if self.keys == "tapped" else None  # the physics step the keys go up
        self._feet = [qb.PART_INDEX[n] for n in qb.FEET]
        self._runner: qb.Runner | None = None
        self._render: Rasteriser | None = None
        self._window = None
        self._clock = None
        self._font = None

    # --- Gymnasium API ----------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self._runner is not None:
            self._runner.destroy()
        noise = None
        if self.reset_noise > 0:
            noise = self.np_random.uniform(-self.reset_noise, self.reset_noise, size=len(qb.PARTS))
        self._runner = qb.Runner(noise, start=self.start, hurdle=self.hurdle, track=self.track)
        self._runner.settle(self.settle_steps)
        self._actions = 0
        self._keys = np.zeros(4, dtype=np.float32)
        self._fell = self._finished = False
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._info()

    def step(self, action: Any):
        if self._runner is None:
            raise RuntimeError("QWOPEnv.step before reset")
        if self._fell or self._finished:
            raise RuntimeError("QWOPEnv.step after the episode ended: call reset")
        a = checks.discrete_action(self.action_space, action)
        runner = self._runner
        runner.set_keys(*self._action_tuples[a])
        self._keys = self._action_keys[a].astype(np.float32)
        x0 = runner.torso.position[0]
        flags, touching, bodies = runner.contacts.fell_flags, runner.contacts.touching, runner.bodies
        steps = 0
        for k in range(self.frame_skip):
            if k == self._release:
                runner.set_keys(False, False, False, False)
            runner.step()
            steps += 1
            if any(flags[i] for i in self._fall_parts):
                self._fell = True
                break
            if any(touching[i] and bodies[i].position[0] >= qb.FINISH_X for i in self._feet):
                self._finished = True
                break
        self._actions += 1
        terminated = self._fell or self._finished
        truncated = not terminated and self.time_limit is not None and self._actions >= self.time_limit
        if self.reward_type == "survive":
            reward = 0.0 if self._fell else 1.0
        else:
            metres = (runner.torso.position[0] - x0) / qb.UNITS_PER_METRE
            reward = metres / (steps * qb.TIMESTEP) - self.step_cost
            if self._finished:
                reward += self.finish_bonus
            if self._fell:
                reward -= self.fall_penalty
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(reward), terminated, truncated, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("QWOPEnv.render() without a render_mode: pass render_mode='rgb_array' or 'human'")
            return None
        if self._runner is None:
            raise RuntimeError("QWOPEnv.render before reset")
        if self._render is None:
            self._render = Rasteriser(self.render_size)
        frame = self._render.rgb(self._runner.poses(), full_view(self._runner.torso.position[0], self.render_size,
                                                                 width=self.render_size[1] / 10.0),
                                 self._runner.hurdle_boxes())
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def close(self) -> None:
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None
        if self._runner is not None:
            self._runner.destroy()
            self._runner = None

    # --- helpers ----------------------------------------------------------------------------------------------

    @property
    def runner(self) -> qb.Runner | None:
        """The Box2D world of the current episode (for tools: the play command, tests)."""
        return self._runner

    def _info(self) -> dict[str, Any]:
        runner = self._runner
        assert runner is not None
        return {
            "distance": float(runner.torso.position[0] / qb.UNITS_PER_METRE),
            "time": runner.steps * qb.TIMESTEP,
            "game_time": runner.steps * qb.GAME_CLOCK_STEP,
            "fell": self._fell,
            "finished": self._finished,
        }

    def _observation(self) -> np.ndarray:
        runner = self._runner
        assert runner is not None
        if self.obs_type == "pixels":
            if self.pixel_view == "full":
                view = full_view(runner.torso.position[0], self.pixel_size)
            else:
                view = crop_view(runner.hip_centre(), self.pixel_size)
            boxes = runner.hurdle_boxes()
            if self.pixel_color == "grey":
                return self._pixels.grey(runner.poses(), view, boxes)
            return np.ascontiguousarray(self._pixels.rgb(runner.poses(), view, boxes).transpose(2, 0, 1))
        s = runner.state()  # x, y (down), angle (clockwise), vx, vy (down), w
        tx = s[0, 0]
        out = np.empty((len(qb.PARTS), 5))
        out[:, 0] = (s[:, 0] - tx) / qb.UNITS_PER_METRE
        out[0, 0] = tx / qb.FINISH_X
        out[:, 1] = (qb.TRACK_Y - s[:, 1]) / qb.UNITS_PER_METRE
        out[:, 2] = -(np.remainder(s[:, 2] + np.pi, 2 * np.pi) - np.pi) / np.pi
        out[:, 3] = s[:, 3] / qb.UNITS_PER_METRE
        out[:, 4] = -s[:, 4] / qb.UNITS_PER_METRE
        np.clip(out, -_STATE_BOUND, _STATE_BOUND, out=out)
        return np.concatenate([out.ravel(), self._keys]).astype(np.float32)

    def _show(self, frame: np.ndarray) -> None:
        import pygame

        h, w = frame.shape[:2]
        if self._window is None:
            pygame.display.init()
            pygame.display.set_caption("dqnlab/QWOP-v0")
            self._window = pygame.display.set_mode((w, h))
            self._clock = pygame.time.Clock()
            pygame.font.init()
            self._font = pygame.font.Font(None, 32)
        pygame.event.pump()
        surface = pygame.surfarray.make_surface(frame.swapaxes(0, 1))
        info = self._info()
        text = self._font.render(f"{info['distance']:6.1f} m   {info['game_time']:6.2f} s", True, (20, 20, 20))
        surface.blit(text, (12, 10))
        self._window.blit(surface, (0, 0))
        pygame.display.flip()
        self._clock.tick(self.metadata["render_fps"])

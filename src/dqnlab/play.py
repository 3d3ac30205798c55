"""``dqnlab play qwop``: a person runs the QWOP runner with the keyboard, in a pygame window.

Q, W, O, P as in the game (hold any combination; it becomes the action of study 001's letter, A..P), R restarts,
Esc or closing the window quits. The distance, the race clock (the game's: 1/30 s a physics step) and the keys
held are on screen; after a fall or the finish the runner stays down until R. One action every 0.08 s of physics
(frame skip 2), drawn at ``fps`` frames a second (12.5 is real time).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

KEYS = "qwop"


@dataclass
class PlayLog:
    """What a session did: actions taken, restarts, and each attempt's distance, time and ending."""

    actions: list[int] = field(default_factory=list)
    restarts: int = 0
    attempts: list[dict[str, Any]] = field(default_factory=list)


def action_of(held: dict[str, bool]) -> int:
    """The action index of the keys held: bits (Q, W, O, P), 001's letter order (J = Q+P = 9)."""
    return 8 * held["q"] + 4 * held["w"] + 2 * held["o"] + held["p"]


def play_qwop(seed: int | None = None, fps: float = 12.5, max_frames: int | None = None,
              before_frame: Callable[[int], None] | None = None) -> PlayLog:
    """Open the window and play until Esc (or ``max_frames``). ``before_frame(i)`` runs before frame ``i``'s
    events are read (tests post key events there)."""
    import gymnasium as gym
    import pygame

    import dqnlab.envs  # noqa: F401  (registers dqnlab/QWOP-v0)
    from dqnlab.envs.qwop.body import LETTERS

    env = gym.make("dqnlab/QWOP-v0", render_mode="rgb_array", time_limit=None)
    pygame.display.init()
    pygame.font.init()
    font = pygame.font.Font(None, 30)
    log = PlayLog()
    held = dict.fromkeys(KEYS, False)
    codes = {getattr(pygame, f"K_{k}"): k for k in KEYS}
    try:
        env.reset(seed=seed)
        frame = env.render()
        window = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
        pygame.display.set_caption("dqnlab play qwop: Q W O P to run, R restarts, Esc quits")
        clock = pygame.time.Clock()
        info = {"distance": 0.0, "time": 0.0, "game_time": 0.0, "fell": False, "finished": False}
        over, i = False, 0
        running = True
        while running and (max_frames is None or i < max_frames):
            if before_frame is not None:
                before_frame(i)
            for event in pygame.event.get():
                if event.type == pygame.QUIT or (event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE):
                    running = False
                elif event.type in (pygame.KEYDOWN, pygame.KEYUP) and event.key in codes:
                    held[codes[event.key]] = event.type == pygame.KEYDOWN
                elif event.type == pygame.KEYDOWN and event.key == pygame.K_r:
                    log.attempts.append({**info, "restarted": True})
                    log.restarts += 1
                    env.reset()
                    over = False
            if not running:
                break
            if not over:
                action = action_of(held)
                _, _, terminated, truncated, info = env.step(action)
                log.actions.append(action)
                if terminated or truncated:
                    over = True
                    log.attempts.append({**info, "restarted": False})
            frame = env.render()
            surface = pygame.surfarray.make_surface(frame.swapaxes(0, 1))
            keys = "".join(k.upper() if held[k] else "." for k in KEYS)
            hud = f"{info['distance']:6.1f} m   {info['game_time']:6.2f} s   keys {keys} ({LETTERS[action_of(held)]})"
            surface.blit(font.render(hud, True, (20, 20, 20)), (12, 10))
            if over:
                end = "FINISHED 100 m!" if info["finished"] else "fell"
                surface.blit(font.render(f"{end}  R: run again   Esc: quit", True, (180, 30, 30)), (12, 40))
            window.blit(surface, (0, 0))
            pygame.display.flip()
            clock.tick(fps)
            i += 1
    finally:
        env.close()
        pygame.display.quit()
    return log

"""`dqnlab play qwop` starts and steps with injected key events, without a display (SDL's dummy driver)."""

from __future__ import annotations

import os

import pytest

pytest.importorskip("pygame")


@pytest.fixture(autouse=True)
def no_display(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")


def test_keys_become_actions_and_r_restarts():
    import pygame

    from dqnlab.play import action_of, play_qwop

    assert action_of({"q": True, "w": False, "o": False, "p": True}) == 9  # J = Q+P
    assert action_of(dict.fromkeys("qwop", False)) == 0

    def post(i: int) -> None:
        def key(kind, code):
            pygame.event.post(pygame.event.Event(kind, key=code))

        if i == 0:
            key(pygame.KEYDOWN, pygame.K_q)
            key(pygame.KEYDOWN, pygame.K_p)
        if i == 10:
            key(pygame.KEYUP, pygame.K_q)
            key(pygame.KEYUP, pygame.K_p)
            key(pygame.KEYDOWN, pygame.K_w)
        if i == 20:
            key(pygame.KEYDOWN, pygame.K_r)
        if i == 25:
            key(pygame.KEYDOWN, pygame.K_ESCAPE)

    log = play_qwop(seed=0, fps=1000, max_frames=100, before_frame=post)
    assert os.environ["SDL_VIDEODRIVER"] == "dummy"
    assert log.actions[:10] == [9] * 10 and log.actions[10:20] == [4] * 10  # J while Q+P held, then E (W)
    assert log.restarts == 1 and log.attempts[0]["restarted"] and log.attempts[0]["time"] > 0
    assert len(log.actions) == 25  # Esc on frame 25 quits before its step

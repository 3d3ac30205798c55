"""The judge as a state machine over Counters: evaluation cadence, best, solved, streaks and the stop reason.
No environment, no network: only numbers in, counters and verdicts out."""

from __future__ import annotations

from dqnlab.config import load_config
from dqnlab.training.judge import Judge
from dqnlab.training.state import Counters


def judge(*overrides: str) -> Judge:
    tc = load_config("cartpole", list(overrides)).train
    return Judge(tc, Counters(next_eval_at=tc.eval_every))


def test_eval_cadence_skips_past_a_long_vector_step():
    j = judge("train.eval_every=100")
    j.c.env_steps = 99
    assert not j.eval_due()
    j.c.env_steps = 250  # a vector step may jump over several marks: one evaluation, the next at 300
    assert j.eval_due() and j.c.next_eval_at == 300
    assert not j.eval_due()
    j.c.env_steps = 300
    assert j.eval_due() and j.c.next_eval_at == 400


def test_no_evaluations_when_eval_every_is_zero():
    j = judge("train.eval_every=0", "train.stop_after_evals=null")
    j.c.env_steps = 10**6
    assert not j.eval_due()


def test_best_solved_and_the_eval_streak_stop():
    j = judge("train.stop_threshold=100", "train.stop_after_evals=2", "train.stop_metric=return")
    c = j.c
    c.env_steps = 10
    assert j.evaluation(50.0, 50.0, 10.0).best and c.best_eval_step == 10
    c.env_steps, c.train_wall_s = 20, 1.23456
    v = j.evaluation(120.0, 120.0, 90.0)
    assert v.best and v.value == 120.0 and c.solved_at_step == 20 and c.solved_at_train_s == 1.235
    assert c.eval_streak == 1 and j.stop_reason is None
    c.env_steps = 30
    assert not j.evaluation(110.0, 110.0, 100.0).best and c.best_eval_mean == 120.0 and c.best_eval_step == 20
    assert c.eval_streak == 2 and j.stop_reason == "eval mean return >= 100.0 for 2 evaluations in a row"
    assert (c.evals, c.last_eval_mean, c.last_eval_min, c.last_eval_step) == (3, 110.0, 100.0, 30)


def test_a_miss_breaks_the_streak_but_not_solved():
    j = judge("train.stop_threshold=100", "train.stop_after_evals=2")
    j.c.env_steps = 10
    j.evaluation(150.0, 150.0, 150.0)
    j.c.env_steps = 20
    j.evaluation(90.0, 90.0, 90.0)
    assert j.c.eval_streak == 0 and j.c.solved_at_step == 10 and j.stop_reason is None


def test_by_score_the_best_keeps_return_and_score_apart():
    j = judge("train.stop_metric=score", "train.stop_threshold=null", "train.stop_after_evals=null")
    c = j.c
    c.env_steps = 10
    j.evaluation(-120.0, 13.0, -150.0)
    c.env_steps = 20
    assert not j.evaluation(-100.0, 12.0, -110.0).best  # a higher return, a lower score: not the best
    assert (c.best_eval_mean, c.best_eval_score, c.best_eval_step) == (-120.0, 13.0, 10)
    assert (c.last_eval_mean, c.last_eval_score) == (-100.0, 12.0)


def test_episode_streak_and_max_episodes_stop_and_checkpoint_cadence():
    j = judge("train.stop_threshold=200", "train.stop_after_episodes=2", "train.stop_after_evals=null",
              "train.max_episodes=5", "train.checkpoint_every_episodes=2")
    assert not j.episode({"return": 250.0, "score": 250.0})  # episode 1: no checkpoint yet
    assert j.episode({"return": 10.0, "score": 10.0})  # episode 2: a checkpoint is due; the streak breaks
    assert j.stop_reason is None and j.c.episode_streak == 0
    j.episode({"return": 201.0, "score": 201.0})
    j.episode({"return": 200.0, "score": 200.0})
    assert j.stop_reason == "return >= 200.0 for 2 episodes in a row" and j.c.episodes == 4
    j.c.stop_reason = None
    j.episode({"return": 0.0, "score": 0.0})
    assert j.stop_reason == "reached train.max_episodes = 5"
    assert j.c.recent_returns == [250.0, 10.0, 201.0, 200.0, 0.0]


def test_finish_names_the_step_limit_only_when_nothing_else_stopped_it():
    j = judge("train.total_steps=1000")
    j.finish()
    assert j.stop_reason == "reached train.total_steps = 1000"
    j.stop_requested("paused at env step 5")
    j.finish()
    assert j.stop_reason == "paused at env step 5"


def test_stop_on_the_mean_of_the_last_episodes():
    """Study 002's code on CartPole stops once the mean of the last 10 training scores is above 495; here a window
    of 3 and a threshold of 496, by hand."""
    j = judge("train.stop_threshold=496", "train.stop_mean_episodes=3", "train.stop_strict=true",
              "train.stop_after_evals=null", "train.stop_after_episodes=null")
    for ret, window, stopped in [
        (500.0, [500.0], False), (500.0, [500.0, 500.0], False),  # the window is not full yet: mean 500, no stop
        (488.0, [500.0, 500.0, 488.0], False),  # 1488 / 3 = 496: not above 496
        (500.0, [500.0, 488.0, 500.0], False),  # the first 500 left: 496 again
        (497.0, [488.0, 500.0, 497.0], False),  # 1485 / 3 = 495
        (500.0, [500.0, 497.0, 500.0], True),  # the 488 left: 1497 / 3 = 499 > 496
    ]:
        j.episode({"return": ret, "score": ret})
        assert j.c.stop_window == window and (j.stop_reason is not None) == stopped, (ret, window)
    assert j.stop_reason == "mean return of the last 3 episodes 499 > 496.0"
    # at least the threshold (the default): the mean of exactly 496 stops
    k = judge("train.stop_threshold=496", "train.stop_mean_episodes=3", "train.stop_after_evals=null",
              "train.stop_after_episodes=null")
    for ret in (500.0, 500.0, 488.0):
        k.episode({"return": ret, "score": ret})
    assert k.stop_reason == "mean return of the last 3 episodes 496 >= 496.0"


def test_stop_strict_applies_to_the_streaks_and_solved_too():
    j = judge("train.stop_threshold=500", "train.stop_after_episodes=2", "train.stop_strict=true",
              "train.stop_after_evals=2")
    j.episode({"return": 500.0, "score": 500.0})
    j.episode({"return": 500.0, "score": 500.0})
    assert j.stop_reason is None and j.c.episode_streak == 0  # 500 is not above 500
    j.c.env_steps = 10
    j.evaluation(500.0, 500.0, 500.0)
    assert j.c.solved_at_step is None and j.c.eval_streak == 0
    j.evaluation(500.5, 500.5, 500.0)
    assert j.c.solved_at_step == 10


def test_stop_mean_episodes_needs_a_threshold():
    import pytest

    from dqnlab.config import ConfigError

    with pytest.raises(ConfigError, match="stop_mean_episodes need train.stop_threshold"):
        load_config("cartpole", ["train.stop_threshold=null", "train.stop_after_evals=null",
                                 "train.stop_mean_episodes=10"])

"""The run loop, top to bottom: act, step, transform the reward, store, learn, judge, record.

The parts it drives are built by ``parts.assemble``; the entry points that make the run folder and call it are
in ``run.py``. Each step of every environment copy:

  1. act       epsilon-greedy actions from the online network (collect.py)
  2. step      the vector environment steps; the autoreset step after an episode's end is masked out
  3. learned   the reward and terminal the agent learns from (rewards.py: shaping, clipping, life loss)
  4. store     the valid transitions go into the replay, through the n-step folder where there is one
  5. episodes  the episodes that ended are counted, judged (streaks) and written to metrics.csv
  6. learn     the gradient steps owed by now (learn.py); then the agent hears of the episodes that ended
               (agent.target_update = episode copies the target network)
  7. judge     an evaluation when due: best weights, solved, the stop (judge.py), a row of evals.csv
  8. record    a checkpoint when due, the progress line
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from dqnlab.agent.explore import epsilon as epsilon_at
from dqnlab.training import state
from dqnlab.training.demos import store_demonstrations
from dqnlab.training.evaluate import eval_seed
from dqnlab.training.faults import diverged
from dqnlab.training.interrupt import StopFlag
from dqnlab.training.learn import Diverged
from dqnlab.training.parts import Parts
from dqnlab.training.records import Records, eval_row

# An evaluation seam: (env step or population step, each member's mean return, None for a member not evaluated
# then) -> a stop reason, or None.
OnEval = Callable[[int, list[float | None]], str | None]


def loop(run: Parts, pause_at: int | None = None, on_eval: OnEval | None = None) -> dict[str, Any]:
    """Run to the configured end (or an early stop) and return the summary. ``pause_at``: stop once this many env
    steps are done, as an interruption would (checkpoint, status 'interrupted'), so that ``resume`` continues.
    ``on_eval(env_step, [mean return])``: called after each evaluation of the loop (not the last one ``finish``
    adds); a reason it returns stops the run there, finished, with that stop reason (a search's pruning). It
    draws nothing, so a run with it is the run without it up to that stop."""
    cfg, tc, c = run.cfg, run.cfg.train, run.c
    collector, judge, stats = run.collector, run.judge, run.stats
    records = Records(run.run_dir, cfg, collector.num_envs, resumed=c.env_steps > 0)
    start(run)
    t_start = t_mark = time.perf_counter()
    checkpoint_due = False
    status = "running"
    eps = epsilon_at(cfg.explore, c.env_steps, c.episodes, run.agent.updates)
    with StopFlag() as stop, run.write_guard():
        try:
            while c.env_steps < tc.total_steps and judge.stop_reason is None:
                if stop.requested or (pause_at is not None and c.env_steps >= pause_at):
                    judge.stop_requested("interrupted (Ctrl-C / SIGTERM)" if stop.requested
                                         else f"paused at env step {c.env_steps}")
                    status = "interrupted"
                    break
                eps = epsilon_at(cfg.explore, c.env_steps, c.episodes, run.agent.updates)  # 1. act
                actions, q_taken = collector.act(eps)
                episodes_before = c.episodes
                checkpoint_due |= collect(run, records, actions, q_taken, eps,  # 2.-5.
                                          c.wall_s + time.perf_counter() - t_start)
                try:  # 6. learn
                    run.learner.learn_due()
                except Diverged as d:
                    run.try_summary("diverged")
                    raise diverged(run.run_dir, d.loss, c.env_steps, d.updates, d.advice) from None
                run.agent.episodes_ended(c.episodes - episodes_before)  # agent.target_update = episode
                now = time.perf_counter()
                c.train_wall_s += now - t_mark
                if judge.eval_due():  # 7. judge
                    mean = evaluate(run, records)
                    scored = f", score {c.last_eval_score:.2f}" if stats.scored else ""
                    run.progress.message(f"eval at step {c.env_steps}: mean return {mean:.1f}{scored}")
                    reason = on_eval(c.env_steps, [mean]) if on_eval is not None else None
                    if reason:
                        judge.stop_requested(reason)
                if checkpoint_due:  # 8. record
                    checkpoint_due = False
                    run.save("running")
                t_mark = time.perf_counter()
                run.progress.update(c.env_steps, c.episodes, c.recent_returns, eps, c.last_loss)
        finally:
            c.wall_s += time.perf_counter() - t_start
            t_start = time.perf_counter()
    return finish(run, records, status, t_start)


def finish(run: Parts, records: Records, status: str, t_start: float) -> dict[str, Any]:
    """The end of a run (``status`` 'running' unless interrupted): the stop reason named, a last evaluation
    where the weights changed since one, the last checkpoint, the files closed. Returns the summary."""
    c = run.c
    with run.write_guard():
        if status != "interrupted":
            run.judge.finish()
            if c.last_eval_step != c.env_steps:
                evaluate(run, records)
            status = "finished"
        c.wall_s += time.perf_counter() - t_start
        run.save(status)
    run.progress.close()
    records.close()
    run.envs.close()
    run.evaluator.close()
    return run.write_summary(status)


def collect(run: Parts, records: Records, actions: np.ndarray, q_taken: np.ndarray | None, eps: float,
            wall_s: float) -> bool:
    """Steps 2-5 for the actions chosen: step the environments, transform the reward, store, count and record
    the episodes that ended. Returns whether a checkpoint is due (train.checkpoint_every_episodes)."""
    c, collector, stats = run.c, run.collector, run.stats
    try:  # 2. step
        step = collector.step(actions, q_taken)
    except Exception as err:  # noqa: BLE001 - any error of the user's environment
        raise run.environment_fault("step()", err) from err
    reward, terminated = run.transform(step)  # 3. what is learned
    c.env_steps += collector.store(step, reward, terminated)  # 4. store
    if records.values is not None:
        records.values.push(q_taken, reward, step.done, step.valid, c.episodes)
    ended = stats.update(  # 5. the episodes that ended
        step.reward, step.done, step.valid, train_reward=reward, next_obs=step.next_obs,
        terminated=step.terminated, actions=actions, infos=step.infos)
    checkpoint_due = False
    for row in ended.rows():
        checkpoint_due |= run.judge.episode(row)
        records.episode({**row, "episode": c.episodes, "step": c.env_steps, "epsilon": round(eps, 5),
                         "loss": c.last_loss, "wall_s": round(wall_s, 3)})
    collector.advance(step)
    return checkpoint_due


def start(run: Parts) -> None:
    """Reset the environments, or put back the exact state a checkpoint saved; a fresh run stores its
    demonstrations (replay.demonstrations) and is checkpointed at once, so that a kill at any moment leaves one to
    resume."""
    c = run.c
    # A resume without an exact snapshot starts new episodes from seeds of its own, so no episode repeats.
    try:
        run.collector.reset(seed=run.cfg.seed + 7_919 * c.resumes)
    except Exception as err:  # noqa: BLE001 - any error of the user's environment
        raise run.environment_fault("reset()", err) from err
    if run.restored is None:
        store_demonstrations(run)
    if run.restored is not None and run.restored.loop is not None:
        state.restore_loop(run, run.restored)
    run.restored = None
    if c.env_steps == 0:
        with run.write_guard():
            run.save("running")
    else:  # a resume: its summary said finished or interrupted; it says running until the run ends again
        with run.write_guard():
            run.write_summary("running")


def evaluate(run: Parts, records: Records) -> float:
    """Greedy episodes now: judged, written to evals.csv, the best weights kept. Returns the mean return."""
    cfg, c = run.cfg, run.c
    try:
        result = run.evaluator.run(run.agent.greedy, eval_seed(cfg.seed, c.evals), cfg.explore.eval_epsilon,
                                   run.n_actions)
    except Exception as err:  # noqa: BLE001 - any error of the user's environment
        raise run.environment_fault("an evaluation episode's step or reset", err) from err
    return record_evaluation(run, records, result)


def record_evaluation(run: Parts, records: Records, result: Any) -> float:
    """An evaluation's result judged, written to evals.csv, the best weights kept. Returns the mean return."""
    c = run.c
    records.evaluation(eval_row(c.env_steps, result, c.train_wall_s))
    judged = run.judge.evaluation(result.mean, result.score_mean, float(min(result.returns)))
    if judged.best:
        state.save_best(run.ckpt_dir, run.agent.online, c.env_steps, result.mean, result.score_mean)
    return result.mean

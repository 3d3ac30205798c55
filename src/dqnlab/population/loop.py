"""A population's loop: K members step, learn and evaluate together; each keeps its own run folder.

Each member is a single run's ``Parts`` (its own environments, replay, generators, counters, judge and records,
built by ``training.parts.assemble`` from its own config and seed), and goes through the single run's own steps
(``training.loop.collect``: step, transform, store, episodes). What is shared is the computation on networks:
one forward pass of the stacked networks acts for every member (``PopulationAgent.act``), one batched gradient
step updates them all (``PopulationAgent.learn``, on batches gathered from the members' replays in one go), and
one batched evaluation plays every member's greedy episodes at once.

The shared clock. A member's env steps count only real transitions (the step after an episode's end, the
autoreset, is not one), so members drift apart by an episode's worth of steps. What every member does together is
timed by the population's clock instead, the vector steps taken times the copies per member: the gradient steps
owed (train.learning_starts, train_freq, gradient_steps, counted as a single run counts them), and the
evaluations (train.eval_every). Checkpoints are taken for all members at once, when the first member still
training is due one; ``population.json`` then names the checkpoint of each member, so a resume puts the whole
population back exactly where it was.

A member that stops (its stop rule, its budget, a non-finite loss, an error of its environment) ends as a single
run would, and leaves the stack; the others go on.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dqnlab.agent.explore import epsilon as epsilon_at
from dqnlab.errors import RunStopped
from dqnlab.training import loop as single
from dqnlab.training.demos import store_demonstrations
from dqnlab.training.evaluate import eval_seed
from dqnlab.training.interrupt import StopFlag
from dqnlab.training.learn import divergence_advice
from dqnlab.training.parts import Parts
from dqnlab.training.records import Records


@dataclass
class Clock:
    """The population's shared clock and its learning and evaluation counters (saved in population.json)."""

    steps: int = 0  # vector steps x copies per member
    updates: int = 0  # batched gradient steps taken
    skipped: int = 0  # owed but waived while a buffer was too small
    next_eval_at: int = 0
    learn_resume_at: int = 0

    def owed(self, tc: Any) -> int:
        rounds = (self.steps - tc.learning_starts) // tc.train_freq + 1
        return rounds * tc.gradient_steps - self.skipped


@dataclass
class Member:
    parts: Parts
    index: int  # its place among all the population's members
    records: Records | None = None
    status: str = "running"  # then finished, interrupted, diverged or environment error
    summary: dict[str, Any] | None = None
    error: str | None = None
    saved_step: int | None = None  # the env step of its checkpoint that belongs to the population's last one
    t_start: float = field(default_factory=time.perf_counter)


class PopulationLoop:
    """Drives the members (``Member``) with a stacked agent (``dqnlab.population.stacked.PopulationAgent``) and
    their shared replays (``dqnlab.population.replay.SharedReplays``, or None to sample each member's replay on
    its own: prioritized replay, frame-stored pixels)."""

    def __init__(self, members: list[Member], agent: Any, shared: Any, clock: Clock, progress: Any,
                 on_checkpoint: Any, evaluate_many: Any = None, on_eval: Any = None):
        self.members, self.agent, self.shared, self.clock = members, agent, shared, clock
        self.active = [m for m in members if m.status == "running"]
        self.tc = members[0].parts.cfg.train
        self.copies = members[0].parts.collector.num_envs
        self.progress = progress
        self.on_checkpoint = on_checkpoint  # (members, clock) -> None: population.json, after the members' saves
        self.saved_clock = replace(clock)  # the clock of the members' checkpoints that population.json names
        self.evaluate_many = evaluate_many
        self.with_values = bool(self.tc.record_values)
        self.on_eval = on_eval  # training.loop.OnEval: (population step, the members' means) -> a stop reason

    # ------------------------------------------------------------------ the loop

    def run(self, pause_at: int | None = None) -> str:
        """Train until every member stopped; returns 'finished' or 'interrupted'."""
        for m in self.active:
            m.records = Records(m.parts.run_dir, m.parts.cfg, self.copies, resumed=m.parts.c.env_steps > 0)
            m.t_start = time.perf_counter()
        self._start()
        t_mark = time.perf_counter()
        status = "finished"
        with StopFlag() as stop:
            while self.active:
                if stop.requested or (pause_at is not None and self.clock.steps >= pause_at):
                    status = "interrupted"
                    reason = ("interrupted (Ctrl-C / SIGTERM)" if stop.requested
                              else f"paused at population step {self.clock.steps}")
                    for m in self.active:
                        m.parts.judge.stop_requested(reason)
                    self._end(list(self.active), "interrupted")
                    break
                episodes_before = [m.parts.c.episodes for m in self.active]
                stack = list(self.active)
                epsilons = self._act_and_collect()
                self.clock.steps += self.copies
                self._learn()
                self._episodes_ended(stack, episodes_before)
                now = time.perf_counter()
                for m in self.active:
                    m.parts.c.train_wall_s += now - t_mark
                if self.tc.eval_every and self.clock.steps >= self.clock.next_eval_at:
                    while self.clock.next_eval_at <= self.clock.steps:
                        self.clock.next_eval_at += self.tc.eval_every
                    self._evaluate(list(self.active))
                    self._ask_on_eval()
                self._finish_stopped()
                if self._checkpoint_due:
                    self._checkpoint_due = False
                    self.save_all("running")
                t_mark = time.perf_counter()
                self._progress(epsilons)
        self.progress.close()
        return status

    def _start(self) -> None:
        self._checkpoint_due = False
        for m in list(self.active):
            try:
                single.start(m.parts) if m.parts.c.env_steps > 0 else self._reset(m)
            except RunStopped as err:
                self._drop(m, "environment error", str(err))
        if self.clock.steps == 0:
            self.save_all("running")

    def _reset(self, m: Member) -> None:
        """A new member: its environments reset with its seed, its demonstrations stored (replay.demonstrations),
        no checkpoint of its own yet (save_all makes them all at once)."""
        run = m.parts
        try:
            run.collector.reset(seed=run.cfg.seed + 7_919 * run.c.resumes)
        except Exception as err:  # noqa: BLE001 - any error of the user's environment
            raise run.environment_fault("reset()", err) from err
        if run.restored is None:
            store_demonstrations(run)

    def _act_and_collect(self) -> list[float]:
        """Steps 1-5 of every member: one forward pass for all, then each member's own step, store, episodes."""
        epsilons = [epsilon_at(m.parts.cfg.explore, m.parts.c.env_steps, m.parts.c.episodes,
                               int(self.agent.updates[j])) for j, m in enumerate(self.active)]
        obs = np.stack([m.parts.collector.obs for m in self.active])
        rngs = [m.parts.rng for m in self.active]
        if self.active[0].parts.collector.mask is None:  # members share env: all masked or none
            actions, q_taken = self.agent.act(obs, np.asarray(epsilons), rngs, with_values=self.with_values)
        else:
            mask = np.stack([m.parts.collector.mask for m in self.active])
            actions, q_taken = self.agent.act(obs, np.asarray(epsilons), rngs, with_values=self.with_values,
                                              mask=mask)
        lead = self.active[0]
        for j, m in enumerate(list(self.active)):
            run = m.parts
            try:
                due = single.collect(run, m.records, actions[j], None if q_taken is None else q_taken[j],
                                     epsilons[j], run.c.wall_s + time.perf_counter() - m.t_start)
            except RunStopped as err:
                self._drop(m, "environment error", str(err))
                continue
            if due and m is lead:
                self._checkpoint_due = True
        return epsilons

    def _episodes_ended(self, stack: list[Member], episodes_before: list[int]) -> None:
        """Tell the stacked agent how many episodes each member still in it ended this step (after the step's
        gradient steps, as a single run does): agent.target_update = episode copies those members' targets."""
        before = dict(zip(map(id, stack), episodes_before, strict=True))
        self.agent.episodes_ended([m.parts.c.episodes - before[id(m)] for m in self.active])

    def _learn(self) -> None:
        """The gradient steps the shared clock owes, one batched step of every member each."""
        tc, clock = self.tc, self.clock
        if clock.steps < tc.learning_starts or not self.active:
            return
        due = clock.owed(tc)
        batch_size = self.active[0].parts.cfg.replay.batch_size
        if clock.steps < clock.learn_resume_at or min(len(m.parts.replay) for m in self.active) < batch_size:
            clock.skipped += max(0, due - clock.updates)
            return
        info = None
        while clock.updates < due:
            batch = self._sample(batch_size)
            info = self.agent.learn(batch)
            self._priorities(batch, info)
            clock.updates += 1
        if info is None:
            return
        losses = np.asarray(info.loss_tensor.detach().cpu().numpy(), dtype=np.float64).reshape(-1)
        for m, loss in zip(list(self.active), losses, strict=True):
            if math.isfinite(loss):
                m.parts.c.last_loss = float(loss)
            else:
                advice = divergence_advice(m.parts.cfg.agent.loss)
                self._drop(m, "diverged", f"{m.parts.run_dir}: training diverged (loss {loss} at env step "
                                          f"{m.parts.c.env_steps}); {advice}, then train it again")

    def _sample(self, batch_size: int) -> Any:
        members = [m.index for m in self.active]
        rngs = [m.parts.rng for m in self.active]
        if self.shared is not None:
            return self.shared.sample(members, batch_size, rngs)
        return stack_batches([m.parts.replay.sample(batch_size, m.parts.rng, int(self.agent.updates[j]))
                              if _prioritized(m.parts.replay) else m.parts.replay.sample(batch_size, m.parts.rng)
                              for j, m in enumerate(self.active)])

    def _priorities(self, batch: Any, info: Any) -> None:
        if self.shared is not None or not any(_prioritized(m.parts.replay) for m in self.active):
            return
        td = info.td_error.abs().cpu().numpy()
        for j, m in enumerate(self.active):
            if _prioritized(m.parts.replay):
                m.parts.replay.update_priorities(batch.indices[j], td[j])

    # ------------------------------------------------------------------ evaluation, checkpoints, the end

    def _evaluate(self, members: list[Member]) -> None:
        """Greedy episodes of the members now, all at once where a batched evaluator is given."""
        if not members:
            return
        for m in members:
            self._export(m)
        results: list[Any]
        if self.evaluate_many is not None and len(members) > 1:
            slots = [self.active.index(m) for m in members]
            try:
                results = self.evaluate_many(
                    [m.parts.evaluator for m in members], lambda obs, mask=None: self._greedy(slots, obs, mask),
                    [eval_seed(m.parts.cfg.seed, m.parts.c.evals) for m in members],
                    [m.parts.cfg.explore.eval_epsilon for m in members], members[0].parts.n_actions)
            except Exception as err:  # noqa: BLE001 - any error of the user's environment
                for m in members:
                    self._drop(m, "environment error", str(m.parts.environment_fault(
                        "an evaluation episode's step or reset", err)))
                return
            for m, result in zip(members, results, strict=True):
                single.record_evaluation(m.parts, m.records, result)
        else:
            for m in members:
                try:
                    single.evaluate(m.parts, m.records)
                except RunStopped as err:
                    self._drop(m, "environment error", str(err))
        done = [m for m in members if m.status == "running"]
        if done and self.progress is not None:
            means = [m.parts.c.last_eval_mean for m in done]
            self.progress.message(f"eval at population step {self.clock.steps}: {len(done)} members, mean return "
                                  f"median {np.median(means):.1f} (min {min(means):.1f}, max {max(means):.1f})")

    def _ask_on_eval(self) -> None:
        """After an evaluation: ``on_eval`` gets each member's mean return, in the population's order (None for a
        member not evaluated now: it has stopped); a stop reason it gives stops every member still training
        (finished)."""
        evaluated = [m for m in self.active if m.parts.c.last_eval_step == m.parts.c.env_steps]
        if self.on_eval is None or not evaluated:
            return
        reason = self.on_eval(self.clock.steps, [m.parts.c.last_eval_mean if m in evaluated else None
                                                 for m in self.members])
        if reason:
            for m in self.active:
                m.parts.judge.stop_requested(reason)

    def _greedy(self, slots: list[int], obs: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Greedy actions [M, copies] of the stack's members at ``slots`` for obs [M, copies, ...], among the
        legal actions where ``mask`` [M, copies, A] is given."""
        full = np.zeros((self.agent.K, *obs.shape[1:]), dtype=obs.dtype)
        full[slots] = obs
        q = self.agent.q_values(full)[slots]
        return q.argmax(axis=-1) if mask is None else np.where(mask, q, -np.inf).argmax(axis=-1)

    def _finish_stopped(self) -> None:
        stopped = [m for m in self.active if m.parts.judge.stop_reason is not None
                   or m.parts.c.env_steps >= m.parts.cfg.train.total_steps]
        if stopped:
            self._end(stopped, "running")

    def _end(self, members: list[Member], status: str) -> None:
        """Members end as single runs end (a last evaluation, a checkpoint, summary.json), then leave the stack."""
        for m in members:
            self._export(m)
            run = m.parts
            try:
                m.summary = single.finish(run, m.records, status, m.t_start)
                m.status = m.summary.get("status", status)
            except RunStopped as err:
                m.status, m.error = "environment error", str(err)
            m.saved_step = run.c.env_steps
        everyone = len(members) == len(self.active)
        self._leave(members)
        if everyone:  # all stop here (an interruption): the population's checkpoint is now
            self.saved_clock = replace(self.clock)
        self.on_checkpoint(self.members, self.saved_clock)

    def _drop(self, m: Member, status: str, error: str) -> None:
        """A member that cannot go on: its summary says why; its last checkpoint stays."""
        if m not in self.active:
            return
        m.status, m.error = status, error
        m.parts.try_summary(status)
        for closing in (m.records, m.parts.envs, m.parts.evaluator):
            try:
                closing.close()
            except Exception:  # noqa: BLE001 - closing a broken environment may fail too
                pass
        self._leave([m])
        if self.progress is not None:
            self.progress.message(f"member {m.index} ({m.parts.run_dir.name}) stopped: {error}")

    def _leave(self, members: list[Member]) -> None:
        keep = [j for j, m in enumerate(self.active) if m not in members]
        if len(keep) != len(self.active):
            self.active = [self.active[j] for j in keep]
            if keep:
                self.agent.keep(keep)

    def save_all(self, status: str) -> None:
        """A checkpoint of every member still training, then population.json naming them."""
        for m in self.active:
            self._export(m)
            with m.parts.write_guard():
                m.parts.save(status)
            m.saved_step = m.parts.c.env_steps
        self.saved_clock = replace(self.clock)
        self.on_checkpoint(self.members, self.saved_clock)

    def _export(self, m: Member) -> None:
        if m in self.active:
            self.agent.export_member(self.active.index(m), m.parts.agent)

    def _progress(self, epsilons: list[float]) -> None:
        if self.progress is None or not self.active:
            return
        recent = [r for m in self.active for r in m.parts.c.recent_returns[-20:]]
        losses = [m.parts.c.last_loss for m in self.active if m.parts.c.last_loss is not None]
        self.progress.update(self.clock.steps, sum(m.parts.c.episodes for m in self.active), recent,
                             float(np.mean(epsilons)) if epsilons else 0.0,
                             float(np.median(losses)) if losses else None,
                             extra=f"  members {len(self.active)}/{len(self.members)}")


def _prioritized(replay: Any) -> bool:
    from dqnlab.replay import PrioritizedReplay

    return isinstance(replay, PrioritizedReplay)


def stack_batches(batches: list[Any]) -> Any:
    """Member batches (replay.Batch each) as one with a member axis."""
    from dqnlab.replay import Batch

    masks = None if batches[0].next_mask is None else np.stack([b.next_mask for b in batches])
    return Batch(**{f: np.stack([getattr(b, f) for b in batches]) for f in
                    ("obs", "action", "reward", "discount", "terminated", "next_obs", "weights", "indices")},
                 next_mask=masks)

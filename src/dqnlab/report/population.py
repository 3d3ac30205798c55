"""The population page: a population folder (``population.json`` and a run folder per member) as one report.

The pooled summary over the members (the IQM of the final evaluations with its bootstrap interval, how many
reached the stop threshold and the median and range of the env steps to it), every member's training curve and
evaluations overlaid with the median over the members and its interquartile band, the members that failed with
their errors, and a row per member: the settings in which the members differ, status, env steps, final and best
evaluation, solved at, wall time, and a link to the member's own report where it has one."""

from __future__ import annotations

import json
from collections.abc import Callable
from html import escape
from pathlib import Path
from typing import Any

import yaml

from dqnlab.population.folder import members as read_members
from dqnlab.population.folder import pooled as pool
from dqnlab.report import plots
from dqnlab.report.page import cell, failures, figure, heading, report_link, status_cell, table, tally
from dqnlab.report.stats import MIN_VALUES_FOR_CI


def _flat(data: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as dotted keys, ``{"agent": {"lr": 1}} -> {"agent.lr": 1}``."""
    if not isinstance(data, dict):
        return {prefix: data}
    out: dict[str, Any] = {}
    for k, v in data.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def _read_config(run_dir: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load((run_dir / "config.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def _differing(configs: list[dict[str, Any]], leave: tuple[str, ...] = ("seed", "name")) -> list[str]:
    """The dotted config fields whose values are not the same in every member (``leave`` aside)."""
    flat = [_flat(c) for c in configs if c]
    keys = sorted({k for f in flat for k in f})
    return [k for k in keys if k not in leave and len({json.dumps(f.get(k), default=str) for f in flat}) > 1]


def _num(value: Any, fmt: str = ".1f") -> str:
    return "-" if value is None else format(value, fmt)


def _pooled_rows(pooled: dict[str, Any], config_read: bool = True) -> list[list[str]]:
    """The pooled summary as (what, value) rows, in words (``config_read``: whether the threshold is known)."""
    rows: list[list[str]] = []

    def row(what: str, value: str) -> None:
        rows.append([f"<td>{escape(what)}</td>", f"<td>{escape(value)}</td>"])

    final = pooled.get("final_eval_mean")
    if final:
        few = (f"; few members (n < {MIN_VALUES_FOR_CI}): the interval is little more than their range"
               if final.get("few") else "")
        row("final evaluation return, IQM over members",
            f"{final['iqm']:.2f} (95% bootstrap interval {final['ci_low']:.2f} to {final['ci_high']:.2f}{few})")
        spread = "" if final.get("std") is None else f", std {final['std']:.2f}"
        row("final evaluation return, mean over members", f"{final['mean']:.2f}{spread} (n = {final['n']})")
    else:
        row("final evaluation return", "no member has evaluated yet")
    threshold = pooled.get("threshold")
    if threshold is not None:
        at = pooled.get("solved_at_step")
        row(f"reached the threshold {threshold:g}", f"{pooled.get('solved', 0)} of {pooled.get('members')} members")
        if at:
            row("env steps to the threshold", f"median {at['median']:.0f} (range {at['min']} to {at['max']})")
    else:
        row("threshold", "none configured (train.stop_threshold)" if config_read else
            "unknown: no member has a readable config.yaml")
    if pooled.get("statuses"):
        row("statuses", ", ".join(f"{n} {st}" for st, n in pooled["statuses"].items()))
    if pooled.get("member_wall_s_max") is not None:
        row("wall time of the slowest member", f"{pooled['member_wall_s_max']:.1f} s")
    return rows


def population_body(pop_dir: Path, tmp: Path, window: int, write_member: Callable[[Path], Any] | None = None
                    ) -> tuple[str, str]:
    """The page's title and body for the population folder ``pop_dir`` (figures drawn into ``tmp``);
    ``write_member(run_dir)`` writes a member's own report before it is linked, where given."""
    members = read_members(pop_dir)
    configs = [_read_config(m.path) for m in members]
    first = next((c for c in configs if c), {})
    name = str(first.get("name") or pop_dir.name)
    statuses = [m.last_status for m in members]
    differ = _differing(configs)
    note = (f"population folder: <code>{escape(str(pop_dir))}</code>; {len(members)} members: "
            f"{escape(tally(statuses))}; members differ in: {escape(', '.join(['seed', *differ]))}")
    parts = heading(f"{name}: a population of {len(members)}", str(first.get("description") or ""), note)

    summaries = [m.summary for m in members if m.summary]
    threshold = _flat(first).get("train.stop_threshold")
    pooled = pool(summaries, threshold if isinstance(threshold, int | float) else None)
    parts.append("<h2>Pooled over the members</h2>")
    if len(summaries) < len(members):
        parts.append(f'<p class="note">{len(summaries)} of {len(members)} members have a summary.json; the others '
                     "have not ended (or not started)</p>")
    parts.append(table(["", "value"], _pooled_rows(pooled, config_read=bool(first))))

    dirs = [m.path for m in members if m.path.is_dir()]
    labels = [m.name for m in members if m.path.is_dir()]
    training = plots.members_band(dirs, tmp / "members_training.png", kind="training", window=window, labels=labels,
                                  title=f"{name}: training, {len(dirs)} members")
    evals = plots.members_band(dirs, tmp / "members_evals.png", kind="evals", labels=labels,
                               title=f"{name}: greedy evaluations, {len(dirs)} members")
    parts.append("<h2>Training</h2>")
    parts.append('<div class="figures">'
                 + figure(training, f"each member's score (or return) per training episode, trailing mean over "
                          f"{window} episodes, against env steps; the median over the members, and the band "
                          "between their 25th and 75th percentiles")
                 + figure(evals, "each member's greedy evaluation mean return against env steps; the median over "
                          "the members and their interquartile band")
                 + "</div>")

    parts += failures([(m.last_status, m.name, m.error) for m in members if m.error])

    parts.append("<h2>Members</h2>")
    rows = []
    for m, cfg in zip(members, configs, strict=True):
        s, flat = m.summary, _flat(cfg)
        known = [cell(s[k]) if s.get(k) is not None else "<td>-</td>"
                 for k in ("env_steps", "episodes", "final_eval_mean", "best_eval_mean", "solved_at_step")]
        rows.append([f"<td>{escape(m.name)}</td>", cell(m.seed), *(cell(flat.get(k)) for k in differ),
                     status_cell(m.last_status), *known, f'<td class="num">{escape(_num(s.get("wall_s")))}</td>',
                     report_link(pop_dir, m.name, write_member)])
    header = ["member", "seed", *differ, "status", "env steps", "episodes", "final eval", "best eval", "solved at",
              "wall s", "report"]
    parts.append(table(header, rows) if rows else '<p class="note">no members</p>')

    if first:
        parts.append("<h2>Config of the first member</h2>")
        parts.append(f"<pre>{escape((members[0].path / 'config.yaml').read_text())}</pre>")
    return name, "\n".join(parts)


__all__ = ["population_body"]

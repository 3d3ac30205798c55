"""dqnlab/QWOP-v0's metrics (study 001): each training episode's distance, race time, fell and finished, from the
env's info at the episode's end; the evaluation's mean and best distance, the shares that finished and fell, the
fastest finishing race time; the report's study 001 figures and greedy distance."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dqnlab.envs.family import EnvIdIs, EvalField, MetricsFamily, Panel, Summary
from dqnlab.envs.qwop import ENV_ID

INFO_KEYS = ("distance", "time", "fell", "finished")


def summarize(infos: Mapping[str, list], lengths: Sequence[int]) -> Summary:
    """Mean and best distance, the share that finished and that fell, the fastest finishing race time (None when
    none finished)."""
    out: Summary = {}
    d = np.asarray(infos["distance"], dtype=float)
    out["distance_mean"], out["distance_max"] = float(d.mean()), float(d.max())
    for key in ("finished", "fell"):
        if key in infos:
            out[key] = float(np.mean(np.asarray(infos[key], dtype=bool)))
    if "finished" in infos and "time" in infos:
        done = np.asarray(infos["finished"], dtype=bool)
        times = np.asarray(infos["time"], dtype=float)[done]
        out["finish_time"] = float(times.min()) if times.size else None
    return out


QWOP = MetricsFamily(
    name="qwop",
    applies=EnvIdIs(ENV_ID),
    metrics_columns=INFO_KEYS,
    info_keys=INFO_KEYS,
    eval_fields=(EvalField("distance_mean", "distance", ".1f", " m"), EvalField("distance_max", "best", ".1f", " m"),
                 EvalField("finished", "finished", ".0%"), EvalField("fell", "fell", ".0%"),
                 EvalField("finish_time", "fastest", ".1f", " s")),
    summarize=summarize,
    summary_needs=("distance",),
    panels=(
        Panel("Actions and distance (study 001)", "study1",
              "action variability (the most common action's share of the episode; letters: which action), actions "
              "executed and distance run, per training episode", column="distance"),
        Panel("QWOP: greedy distance and race time", "qwop_evals",
              "greedy evaluations against env steps: the distance run (finish at 100 m) and, where the episodes "
              "finished, the fastest race time (physics seconds)", file="evals.csv", column="distance_mean"),
    ),
)

"""Each claim against dqnlab's result, read from the studies folder's grid folders (never from live objects).

A claim's trials are those of its grid folder (``<studies folder>/<grid or preset>/``, as ``dqnlab compare``
writes it) whose labels are the claim's cell; the finished ones (``done.json``) are measured, each by the claim's
metric, and their values pooled by the claim's statistic with a 95% percentile bootstrap interval
(``report.stats``). The verdict: *not run* when no trial of the cell has finished, else *reproduced* or *not
reproduced* by the claim's rule. ``STUDIES.md`` lays it out a row per claim; ``studies.json`` holds the numbers.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dqnlab.io import atomic_write_json, atomic_write_text
from dqnlab.report.stats import MIN_VALUES_FOR_CI, bootstrap_ci, summarize
from dqnlab.studies.metrics import NoValue, measure
from dqnlab.studies.schema import Claim, Study

REPRODUCED, NOT_REPRODUCED, NOT_RUN = "reproduced", "not reproduced", "not run"
FEW = "†"  # an interval from fewer than MIN_VALUES_FOR_CI seeds
BEGIN, END = "<!-- studies:begin -->", "<!-- studies:end -->"


@dataclass
class ClaimResult:
    study: str
    claim: str
    quote: str
    source: str
    measured_by: str
    verdict: str
    statistic: str
    value: float | None = None
    ci_low: float | None = None
    ci_high: float | None = None
    n: int = 0
    trials: int = 0
    censored: int = 0
    no_value: list[str] = field(default_factory=list)
    why: str | None = None

    @property
    def few(self) -> bool:
        return 0 < self.n < MIN_VALUES_FOR_CI


def _fmt(x: float) -> str:
    """Four significant digits, no exponent below 10,000: 13.79, -100.2, 0.3333, 500."""
    return f"{x:.4g}" if abs(x) < 10_000 else f"{x:,.0f}"


def rule_text(c: Claim) -> str:
    """The verdict's rule in words: ``IQM within ±25 of 500``."""
    stat = {"iqm": "IQM", "mean": "mean", "median": "median"}[c.statistic]
    t, tol = _fmt(c.target), _fmt(c.tolerance)
    if c.rule == "within":
        return f"{stat} within ±{tol} of {t}"
    if c.rule == "interval":
        widened = f" widened by {tol}" if c.tolerance else ""
        return f"95% interval of the {stat}{widened} holds {t}"
    sign, bound = (">=", c.target - c.tolerance) if c.rule == "at_least" else ("<=", c.target + c.tolerance)
    return f"{stat} {sign} {_fmt(bound)}"


def measured_by(c: Claim) -> str:
    where = f"grid `{c.grid}`" + (f" {'/'.join(c.cell.values())}" if c.cell else "") if c.grid is not None \
        else f"preset `{c.preset}`"
    params = ", ".join(f"{k}={v}" for k, v in c.params.items())
    return f"{where}: `{c.metric}`{f' ({params})' if params else ''}; {rule_text(c)}"


def decide(c: Claim, value: float, low: float, high: float) -> bool:
    """Whether the pooled ``value`` and its interval [low, high] reproduce the claim, by its rule."""
    t, tol = c.target, c.tolerance
    if c.rule == "within":
        return abs(value - t) <= tol
    if c.rule == "interval":
        return low - tol <= t <= high + tol
    if c.rule == "at_least":
        return value >= t - tol
    return value <= t + tol


def cell_trials(folder: Path, cell: dict[str, str]) -> list[dict[str, Any]] | None:
    """The trials of a grid folder whose labels are ``cell``'s (``experiments.table.trial_rows``: grid.json's
    records joined with each finished trial's done.json), or None without a grid folder there."""
    from dqnlab.experiments.table import trial_rows

    try:
        _, rows = trial_rows(folder)
    except (OSError, ValueError, KeyError):
        return None
    return [t for t in rows if all(t["labels"].get(a) == lab for a, lab in cell.items())]


def pooled(values: list[float], statistic: str) -> tuple[float, float, float]:
    """The statistic of the values and its 95% bootstrap interval (the IQM's is ``report.stats.summarize``'s)."""
    if statistic == "iqm":
        s = summarize(values)
        return s["iqm"], s["ci_low"], s["ci_high"]
    fn = np.median if statistic == "median" else np.mean
    low, high = bootstrap_ci(values, lambda x: float(fn(x)))
    return float(fn(np.asarray(values, dtype=np.float64))), low, high


def claim_result(study: Study, c: Claim, studies_dir: Path) -> ClaimResult:
    """One claim measured on what ``studies_dir`` holds."""
    from dqnlab.experiments.trial import read_done

    r = ClaimResult(study.study, c.id, c.quote, c.source, measured_by(c), NOT_RUN, c.statistic)
    trials = cell_trials(studies_dir / c.source_name, c.cell) or []
    r.trials = len(trials)
    folder = studies_dir / c.source_name
    values = []
    for t in trials:
        run_dir = folder / t["run_dir"]
        if read_done(run_dir) is None:  # done.json decides, as trial_status does (grid.json may lag)
            continue
        try:
            m = measure(c.metric, run_dir, c.params)
        except NoValue as e:
            r.no_value.append(f"{t['id']}: {e}")
            continue
        if not math.isfinite(m.value):
            r.no_value.append(f"{t['id']}: not a finite value ({m.value})")
            continue
        values.append(m.value)
        r.censored += m.censored
    if not values and not r.no_value:
        return r
    r.n = len(values)
    if values:
        r.value, r.ci_low, r.ci_high = pooled(values, c.statistic)
        ok = decide(c, r.value, r.ci_low, r.ci_high)
    else:
        ok = False
    r.verdict = REPRODUCED if ok else NOT_REPRODUCED
    r.why = c.why if not ok else None
    return r


def results(studies: list[Study], studies_dir: str | Path) -> list[ClaimResult]:
    return [claim_result(s, c, Path(studies_dir)) for s in studies for c in s.claims]


def result_text(r: ClaimResult) -> str:
    """``IQM 412 [380, 500]† over 3 seeds``, with what did not count."""
    finished = r.n + len(r.no_value)
    if r.verdict == NOT_RUN:
        return f"0 of {r.trials} trials finished" if r.trials else "-"
    parts = []
    if r.value is not None:
        stat = {"iqm": "IQM", "mean": "mean", "median": "median"}[r.statistic]
        parts.append(f"{stat} {_fmt(r.value)} [{_fmt(r.ci_low)}, {_fmt(r.ci_high)}]{FEW if r.few else ''} "
                     f"over {r.n} seed{'s' if r.n != 1 else ''}")
    if r.censored:
        parts.append(f"{r.censored} never stopped (counted at their last episode)")
    if r.no_value:
        parts.append(f"{len(r.no_value)} gave no value ({r.no_value[0]})")
    if finished < r.trials:
        parts.append(f"{r.trials - finished} of {r.trials} trials not finished")
    return "; ".join(parts)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown_table(rows: list[ClaimResult]) -> str:
    """The claims table: study, claim (quoted), how it is measured, dqnlab's result, verdict, why not."""
    out = ["| study | claim | measured by | dqnlab | verdict | why |", "|---|---|---|---|---|---|"]
    for r in rows:
        where = f" ({r.source})" if r.source else ""
        out.append("| " + " | ".join(_cell(x) for x in (
            r.study, f"\"{r.quote}\"{where}", r.measured_by, result_text(r), r.verdict, r.why or "")) + " |")
    if any(r.few for r in rows):
        out += ["", f"{FEW} fewer than {MIN_VALUES_FOR_CI} seeds: the interval is little more than the range of "
                "the seeds' values; run more seeds (`--seeds 10`) for a confidence interval."]
    counts = {v: sum(r.verdict == v for r in rows) for v in (REPRODUCED, NOT_REPRODUCED, NOT_RUN)}
    out += ["", f"{counts[REPRODUCED]} reproduced, {counts[NOT_REPRODUCED]} not reproduced, {counts[NOT_RUN]} "
            "not run."]
    return "\n".join(out) + "\n"


def studies_markdown(rows: list[ClaimResult], command: str) -> str:
    return "\n".join([
        "# The four studies' claims against dqnlab's results", "",
        "Each claim in the study's words, what measures it (grid or preset, metric, and the rule of the verdict), "
        "dqnlab's result over seeds (the statistic with its 95% bootstrap interval) and the verdict; the reason "
        "where a claim is not reproduced. Written by:", "", f"    {command}", "", markdown_table(rows)])


def write(rows: list[ClaimResult], studies_dir: str | Path, command: str) -> Path:
    """STUDIES.md and studies.json in ``studies_dir``; returns STUDIES.md's path."""
    studies_dir = Path(studies_dir)
    studies_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_json(studies_dir / "studies.json", {"claims": [
        {**asdict(r), "result": result_text(r), "few_seeds": r.few} for r in rows]})
    path = studies_dir / "STUDIES.md"
    atomic_write_text(path, studies_markdown(rows, command))
    return path


def rewrite_readme(readme: str | Path, block: str) -> None:
    """Replace what lies between the README's two markers (``BEGIN``, ``END``, each once, in that order) with
    ``block``; ValueError naming the file and the marker otherwise."""
    readme = Path(readme)
    try:
        text = readme.read_text()
    except OSError as err:
        raise ValueError(f"--readme {readme}: cannot read it ({err.strerror or err})") from None
    for marker in (BEGIN, END):
        n = text.count(marker)
        if n != 1:
            raise ValueError(f"--readme {readme}: the marker {marker} appears {n} times; it must appear once, "
                             f"with {BEGIN} before {END} around the table")
    head, rest = text.split(BEGIN, 1)
    if END not in rest:
        raise ValueError(f"--readme {readme}: {END} comes before {BEGIN}; put {BEGIN} first")
    _, tail = rest.split(END, 1)
    atomic_write_text(readme, f"{head}{BEGIN}\n{block.rstrip()}\n{END}{tail}")


__all__ = ["REPRODUCED", "NOT_REPRODUCED", "NOT_RUN", "BEGIN", "END", "ClaimResult", "results", "claim_result",
           "decide", "rule_text", "markdown_table", "write", "rewrite_readme", "result_text"]

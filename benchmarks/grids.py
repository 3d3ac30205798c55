"""The shipped grids, run and tabled: `study2` and `study2code` (study 002's protocol as its text and as its code
give it), `study2gamma` (002's two gammas against the two protocols) and `classic` (dqnlab's tuned presets), each
beside 002's numbers, and `study0` and `study1` (studies 000 and 001), with the grid's wall time; with --speedup,
the grid is run three times from scratch (the local pool with 1 worker, with 2, and Ray with 2) to measure what
parallel trials buy on this machine.

    .venv/bin/python benchmarks/grids.py study2 [--workers 2] [--out DIR]
    .venv/bin/python benchmarks/grids.py classic --speedup
    .venv/bin/python benchmarks/grids.py classic --fuse-ab     # populations against a process per trial

An --out folder that already holds the grid's finished trials is tabled as it is, by the grid file it holds (a
folder that `dqnlab studies --run --seeds 10` wrote keeps its 10 seeds), and its recorded invocations give the
wall time.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import _peers as peers  # noqa: E402
from _results import note_lines as hand_note  # noqa: E402
from _results import publish  # noqa: E402

from dqnlab.experiments import grid_names, load_grid  # noqa: E402
from dqnlab.experiments.backends import make_backend  # noqa: E402
from dqnlab.experiments.runner import run_grid  # noqa: E402

NOTES = Path(__file__).parent / "data"


def grid_of(name: str, out: Path):
    """The grid ``out`` holds (its own grid.yaml, which may have more seeds than the shipped one), else the shipped
    grid ``name``: running the shipped grid into a folder made from another would rewrite the folder's grid."""
    own = out / "grid.yaml"
    return load_grid(own) if own.is_file() else load_grid(name)


def note_lines(name: str) -> list[str]:
    """What a grid's run shows, written by hand in benchmarks/data/grid-NAME-note.md, for the end of its RESULTS
    section, so that a republish keeps it; nothing for a grid without one."""
    return hand_note(NOTES / f"grid-{name}-note.md")


def run(name: str, out: Path, backend: str, workers: int, fuse: str = "auto") -> float:
    t0 = time.perf_counter()
    result = run_grid(grid_of(name, out), out, make_backend(backend, workers), fuse=fuse,
                      on_event=lambda kind, trial, rec: print(f"  {kind}: {trial.id}", flush=True))
    if result.counts.get("finished", 0) != len(result.trials):
        print(f"warning: {result.counts}", flush=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("grid", choices=grid_names())
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, help="grid folder (default: a temporary one)")
    ap.add_argument("--speedup", action="store_true", help="also 1 worker and Ray, each from scratch")
    ap.add_argument("--fuse-ab", action="store_true", help="only: --fuse auto against --fuse off, alternating")
    args = ap.parse_args()
    if args.fuse_ab:
        return fuse_ab(args)
    tmp = Path(tempfile.mkdtemp(prefix=f"dqnlab-{args.grid}-"))
    out = args.out or tmp / f"local{args.workers}"
    run(args.grid, out, "local", args.workers)
    grid = json.loads((out / "grid.json").read_text())
    runs = grid.get("runs", [])
    wall = sum(r["wall_s"] or 0 for r in runs)
    how = "; ".join(f"{r['backend']} x{r['workers']}: {r['trials_run']} trials in {r['wall_s']:.0f} s"
                    for r in runs if r.get("trials_run"))
    lines = [f"## Grid `{args.grid}`", "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {platform.python_version()}, "
             f"{peers.cpu_count()} cores; `python benchmarks/grids.py {args.grid}"
             f"{' --speedup' if args.speedup else ''}{f' --out {args.out}' if args.out else ''}`. "
             f"{len(grid['trials'])} trials; wall time {wall:.0f} s "
             f"({how}).", ""]
    md = (out / "table.md").read_text().split("\n", 2)[2]  # without its title
    lines += [md.strip(), ""]
    if args.speedup:
        walls = {"local, 2 workers": wall}
        walls["local, 1 worker"] = run(args.grid, tmp / "local1", "local", 1)
        walls["ray, 2 workers"] = run(args.grid, tmp / "ray2", "ray", 2)
        base = walls["local, 1 worker"]
        lines += ["Wall time of the whole grid, each from scratch in the same session:", "",
                  "| backend | wall s | speed-up over 1 worker |", "|---|---|---|"]
        lines += [f"| {k} | {v:.1f} | {base / v:.2f}x |" for k, v in walls.items()]
        same = (tmp / "local1" / "table.csv").read_text() == (out / "table.csv").read_text() == \
            (tmp / "ray2" / "table.csv").read_text()
        lines += ["", f"The three tables are {'identical' if same else 'NOT identical'} (same seeds, one torch "
                  "thread per trial).", ""]
    lines += note_lines(args.grid)
    publish(f"## Grid `{args.grid}`", "\n".join(lines))


def fuse_ab(args) -> None:
    """The grid with populations (--fuse auto) and with a process per trial (--fuse off), same workers, one after
    the other from scratch in one session; both wall times and both tables."""
    tmp = Path(tempfile.mkdtemp(prefix=f"dqnlab-{args.grid}-"))
    walls, tables = {}, {}
    for fuse in ("auto", "off"):
        out = tmp / fuse
        walls[fuse] = run(args.grid, out, "local", args.workers, fuse)
        tables[fuse] = (out / "table.md").read_text().split("\n", 2)[2].strip()
        print(f"--fuse {fuse}: {walls[fuse]:.1f} s", flush=True)
    pops = len(list((tmp / "auto" / "populations").rglob("population.json")))
    heading = f"## Grid `{args.grid}`: populations (--fuse auto) against a process per trial (--fuse off)"
    lines = [heading, "",
             f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, {platform.python_version()}, "
             f"{peers.cpu_count()} cores; `python benchmarks/grids.py {args.grid} --fuse-ab --workers "
             f"{args.workers}`: the whole grid from scratch twice in one session, {args.workers} workers each.", "",
             "| | wall s |", "|---|---|",
             f"| --fuse auto ({pops} populations) | {walls['auto']:.1f} |",
             f"| --fuse off (a process per trial) | {walls['off']:.1f} |",
             f"| speed-up | {walls['off'] / walls['auto']:.2f}x |", "",
             "--fuse auto:", "", tables["auto"], "", "--fuse off:", "", tables["off"], ""]
    publish(heading, "\n".join(lines))


if __name__ == "__main__":
    main()

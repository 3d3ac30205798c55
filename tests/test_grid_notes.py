"""benchmarks/grids.py puts a grid's hand-written note (benchmarks/data/grid-NAME-note.md) at the end of its RESULTS
section, so that a republish keeps what was written about the run; the note published is the one kept."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("grids", ROOT / "benchmarks" / "grids.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_grid_without_a_note_adds_nothing():
    assert _script().note_lines("study0") == []


def test_the_classic_grid_note_is_the_one_published(tmp_path, monkeypatch):
    mod = _script()
    lines = mod.note_lines("classic")
    assert lines and lines[0].startswith("What the run of") and lines[-1] == ""
    section = (ROOT / "benchmarks" / "RESULTS.md").read_text().split("## Grid `classic`\n", 1)[1].split("\n## ", 1)[0]
    assert section.rstrip().endswith(lines[0])
    monkeypatch.setattr(mod, "NOTES", tmp_path)
    (tmp_path / "grid-classic-note.md").write_text("\nby hand\n\n")
    assert mod.note_lines("classic") == ["by hand", ""]

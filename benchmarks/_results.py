"""Shared by the benchmark scripts: replace one script's section of benchmarks/RESULTS.md, keeping the rest, and
put a hand-written note (benchmarks/data/) into it."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def publish(heading: str, text: str, write: bool = True) -> None:
    """Print ``text`` and write it to RESULTS.md as the section under ``heading`` (a '## ' line that ``text``
    starts with), replacing an older one; with ``write`` false (a script's dry run), print it only."""
    print("\n" + text)
    if not write:
        return
    old = RESULTS.read_text() if RESULTS.exists() else "# Benchmark results\n"
    if heading in old:
        head, rest = old.split(heading, 1)
        nxt = rest.find("\n## ")
        tail = rest[nxt + 1:] if nxt >= 0 else ""
        new = head + text.rstrip("\n") + ("\n\n" + tail if tail else "")
    else:
        new = old.rstrip("\n") + "\n\n" + text
    RESULTS.write_text(new.rstrip("\n") + "\n")


def note_lines(path: Path) -> list[str]:
    """A hand-written note for a section (its text and a blank line), so that a republish keeps what was written
    about the runs; nothing where there is no such file."""
    return [path.read_text().strip(), ""] if path.is_file() else []

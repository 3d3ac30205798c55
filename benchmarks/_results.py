"""Shared by the benchmark scripts: replace one script's section of benchmarks/RESULTS.md, keeping the rest."""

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

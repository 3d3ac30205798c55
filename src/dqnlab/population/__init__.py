"""Populations: K members (seeds, or settings that change no shape) trained in one process, their networks
stacked so that acting and learning are one batched computation for all; each member writes an ordinary run
folder. ``run.py`` has the entry points, ``loop.py`` the loop, ``stacked.py`` the stacked networks and their
optimizer, ``replay.py`` the members' replays as one set of arrays, ``members.py`` which configs can share one,
``folder.py`` a population folder read back (light: the report and the CLI use it), ``evaluate.py`` every member
evaluated for ``dqnlab eval``."""

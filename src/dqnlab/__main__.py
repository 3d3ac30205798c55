"""python -m dqnlab: the dqnlab command."""

from dqnlab.cli import main

main()

"""The dqnlab process's start-up and exit: the garbage collector is off while main() imports, on again for the
training (with start-up's objects frozen) and for every other command, and everything is frozen for the
shutdown."""

from __future__ import annotations

import gc

import pytest

from dqnlab import cli


@pytest.fixture
def restore_gc():
    yield
    cli._gc_paused = False
    gc.unfreeze()
    gc.enable()


def test_a_training_runs_with_the_collector_on_and_start_up_frozen(restore_gc):
    gc.disable()
    cli._gc_paused = True
    assert cli._training(gc.isenabled) is True
    assert gc.get_freeze_count() > 0 and not cli._gc_paused


def test_in_process_callers_keep_their_collector(restore_gc):
    """The tests (and any program) calling the commands without main() get no freezing."""
    before = gc.get_freeze_count()
    assert cli._training(gc.isenabled) is True
    assert gc.get_freeze_count() == before


@pytest.mark.parametrize("argv", [["dqnlab", "presets"], ["dqnlab", "train", "no-such-preset"]])
def test_main_leaves_the_collector_on_and_everything_frozen(monkeypatch, capsys, restore_gc, argv):
    monkeypatch.setattr("sys.argv", argv)
    with pytest.raises(SystemExit):
        cli.main()
    assert gc.isenabled() and not cli._gc_paused
    assert gc.get_freeze_count() > 0
    capsys.readouterr()


@pytest.mark.parametrize("command, on_at_once", [("eval", True), ("compare", True), ("train", False),
                                                 ("resume", False)])
def test_commands_other_than_training_turn_the_collector_on_before_they_run(restore_gc, command, on_at_once):
    from types import SimpleNamespace

    gc.disable()
    cli._gc_paused = True
    cli._before_command(SimpleNamespace(invoked_subcommand=command))
    assert gc.isenabled() is on_at_once

import io

import pytest

from dqnlab.training.log import CsvLog, Progress, read_csv, truncate_csv


def test_progress_line_names_its_fields():
    buf = io.StringIO()
    p = Progress(1000, stream=buf)
    p.update(0, 0, [], 1.0, None, force=True)
    p.update(500, 12, [100.0] * 5 + [23.0, 24.0] * 10, 0.42, 0.0123, force=True)
    last = buf.getvalue().strip().splitlines()[-1]
    for part in ("step 500/1000", "steps/s", "episodes 12", "return 23.5", "eps 0.420", "loss 0.0123"):
        assert part in last


def test_quiet_progress_prints_nothing():
    buf = io.StringIO()
    Progress(10, enabled=False, stream=buf).update(5, 1, [1.0], 0.5, 0.1, force=True)
    assert buf.getvalue() == ""


def test_csv_torn_last_line_is_ignored_and_truncate(tmp_path):
    f = tmp_path / "m.csv"
    log = CsvLog(f, ["episode", "step"])
    for i in range(1, 5):
        log.write({"episode": i, "step": i * 10})
    log.close()
    with open(f, "a") as fh:
        fh.write("5,5")  # a crash mid-line
    assert [r["episode"] for r in read_csv(f)] == ["1", "2", "3", "4"]
    truncate_csv(f, ["episode", "step"], lambda r: int(r["step"]) <= 20)
    assert f.read_text() == "episode,step\n1,10\n2,20\n"


def test_csv_unknown_key_is_an_error_naming_it_and_the_columns(tmp_path):
    log = CsvLog(tmp_path / "evals.csv", ["step", "mean"])
    with pytest.raises(ValueError, match=r"evals.csv: no column for 'success_rate'; its columns are step, mean"):
        log.write({"step": 1, "mean": 2.0, "success_rate": 0.5})
    log.write({"step": 1})  # a declared column left out is an empty cell
    lenient = CsvLog(tmp_path / "other.csv", ["step"], strict=False)
    lenient.write({"step": 2, "extra": 3})  # dropped
    log.close()
    lenient.close()
    assert (tmp_path / "evals.csv").read_text() == "step,mean\n1,\n"
    assert (tmp_path / "other.csv").read_text() == "step\n2\n"


def test_csv_on_disk_keeps_its_header(tmp_path):
    """A run folder of an older version (more columns) or a resumed run continues under the header it has."""
    f = tmp_path / "metrics.csv"
    f.write_text("episode,step,distance\n1,10,\n")
    log = CsvLog(f, ["episode", "step", "variability"])
    log.write({"episode": 2, "step": 20, "variability": 0.5})  # declared, not on disk: left out
    log.write({"episode": 3, "distance": 1.5})  # on disk: written
    with pytest.raises(ValueError, match="'speed'"):
        log.write({"episode": 4, "speed": 1.0})
    log.close()
    assert f.read_text() == "episode,step,distance\n1,10,\n2,20,\n3,,1.5\n"
    truncate_csv(f, ["episode", "step"], lambda r: int(r["episode"]) <= 2)
    assert f.read_text() == "episode,step,distance\n1,10,\n2,20,\n"
    torn = tmp_path / "torn.csv"
    torn.write_text("epis")  # a crash while writing the header: written anew
    CsvLog(torn, ["episode"]).close()
    assert torn.read_text() == "episode\n"

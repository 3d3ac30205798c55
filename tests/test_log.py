import io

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

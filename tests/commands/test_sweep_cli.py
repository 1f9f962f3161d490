"""`nudgebot sweep`: bad arguments are one line on stderr and exit code 2, before anything runs."""

import pytest

from nudgebot.cli import main


@pytest.mark.parametrize("argv, message", [
    (["--pushes", "3"], "the following arguments are required: --out"),
    (["--pushes", "many", "--out", "OUT"], "argument --pushes: invalid int value: 'many'"),
    (["--pushes", "-1", "--out", "OUT"], "--pushes: expected an integer >= 0, got -1"),
    (["--bumps", "2", "--seed", "-3", "--out", "OUT"], "--seed: expected an integer >= 0"),
    (["--out", "OUT"], "expected --pushes N or --bumps M"),
    (["--pushes", "2", "--workers", "0", "--out", "OUT"], "--workers: expected an integer >= 1, got 0"),
    (["--pushes", "2", "--serial", "--address", "auto", "--out", "OUT"], "expected no --address with it"),
    (["--case", "push-x", "--out", "OUT"], "--case 'push-x': expected an id like push-12"),
    (["--case", "push-1", "--pushes", "2", "--out", "OUT"], "--case reruns the named cases in this process"),
    (["--pushes", "2", "--frobnicate", "--out", "OUT"], "unrecognized arguments: --frobnicate"),
])
def test_bad_arguments_are_one_line_on_stderr_and_exit_2(argv, message, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [str(out) if a == "OUT" else a for a in argv]
    try:
        code = main(["sweep", *argv])
    except SystemExit as stop:  # argparse's own errors leave through SystemExit
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists()  # refused before anything ran


def test_a_case_reruns_by_itself_and_the_last_stdout_line_is_the_summary(tmp_path, capsys):
    import json

    assert main(["sweep", "--case", "bump-1", "--seed", "0", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["bumps"] == 1 and summary["pushes"] == 0 and summary["engine"] == "serial"
    row = json.loads((tmp_path / "results.jsonl").read_text())
    assert row["case"] == "bump-1" and row["outcome"] in ("ok", "false_correction", "incomplete")
    assert (tmp_path / "report.md").exists() and (tmp_path / "failures.png").exists()

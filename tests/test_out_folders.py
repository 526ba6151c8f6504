"""The list of files a command leaves in its --out folder (puma_ftc._manifest): the next
command there replaces those files and no other. Before the list, report and run folders
were known by the names of their files: one's own file named like a report's was removed,
and a folder whose table or metrics.json had been deleted kept the earlier files."""

import json

import pytest

from puma_ftc import _manifest, cli

SHORT = ["test2-nofault", "--duration", "0.1"]


def _names(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_a_report_lists_what_it_wrote_and_the_next_removes_those_only(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["compare", *SHORT, "--out", str(out), "--no-plot", "--traces"]
    assert cli.main(args + ["--controllers", "pid,ctc"]) == 0
    assert json.loads((out / _manifest.NAME).read_text()) == {
        "command": "compare",
        "files": ["table.csv", "table.md", "traces/ctc.npz", "traces/pid.npz"]}
    (out / "fig09_errors.png").write_text("mine")  # a report's name, one's own file
    (out / "traces" / "aft2bc.npz").write_text("mine")
    (out / "table.md").unlink()  # by hand: the folder is still the report's
    (out / "table.csv").unlink()
    capsys.readouterr()
    assert cli.main(args + ["--controllers", "pid"]) == 0
    assert capsys.readouterr().out.endswith(
        "removed 1 file of the earlier one there (traces/ctc.npz)\n")
    assert _names(out) == [_manifest.NAME, "fig09_errors.png", "table.csv", "table.md",
                           "traces/aft2bc.npz", "traces/pid.npz"]
    assert (out / "fig09_errors.png").read_text() == "mine"


def test_a_run_lists_what_it_wrote_and_the_next_removes_those_only(tmp_path):
    out = tmp_path / "r"
    args = ["run", *SHORT, "--controller", "pid", "--out", str(out)]
    assert cli.main(args + ["--csv"]) == 0
    assert json.loads((out / _manifest.NAME).read_text())["files"] == [
        "metrics.json", "trace.csv", "trace.npz"]
    (out / "payload.png").write_text("mine")  # a run's figure's name
    (out / "metrics.json").unlink()
    assert cli.main(args) == 0
    assert _names(out) == [_manifest.NAME, "metrics.json", "payload.png", "trace.npz"]


def test_an_edited_list_removes_nothing_outside_its_folder(tmp_path):
    out, precious = tmp_path / "out", tmp_path / "precious.txt"
    (out / "sub").mkdir(parents=True)
    for path in (precious, out / "a.txt", out / "sub" / "b.txt"):
        path.write_text("x")
    names = ["a.txt", "sub/b.txt", "../precious.txt", str(precious), "sub/../a.txt",
             "./a.txt", "sub//b.txt", "", 3, None, "sub", "missing.txt",
             _manifest.NAME]
    (out / _manifest.NAME).write_text(json.dumps({"command": "run", "files": names}))
    assert _manifest.listed(out, "run") == [out / "a.txt", out / "sub" / "b.txt"]
    assert _manifest.listed(out, "compare") is None  # another command's list
    assert _manifest.command_of(out) == "run"


@pytest.mark.parametrize("text", ["", "not json", "[]", '{"command": "run"}',
                                  '{"command": 1, "files": []}', '{"files": []}'])
def test_a_list_that_cannot_be_read_is_none(tmp_path, text):
    (tmp_path / _manifest.NAME).write_text(text)
    assert _manifest.listed(tmp_path, "run") is None and _manifest.command_of(tmp_path) is None


def test_a_folder_listed_as_another_commands_is_refused(tmp_path, capsys):
    """Known by its list alone (the run's metrics.json deleted), a run's folder is still
    not compare's."""
    out = tmp_path / "r"
    assert cli.main(["run", *SHORT, "--controller", "pid", "--out", str(out)]) == 0
    (out / "metrics.json").unlink()
    capsys.readouterr()
    assert cli.main(["compare", *SHORT, "--controllers", "pid", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"puma-ftc: error: --out {out} holds the output of `puma-ftc run` (its list of "
        f"files, {_manifest.NAME}): choose another directory\n")


SMALL = {"options": {"duration": 0.1}, "fixed": {"scenario": "test2", "fault.kind": "none"},
         "grid": {"controller": ["pid"]}}


def test_a_campaign_lists_its_files_and_a_fresh_folder_keeps_figures_of_ones_own(tmp_path):
    """A fresh folder's sweep_IAE.png was removed as an earlier spec's figure."""
    from puma_ftc.campaign import LocalExecutor, run_campaign

    (tmp_path / "sweep_IAE.png").write_text("mine")
    res = run_campaign(SMALL, tmp_path, LocalExecutor(1), progress=False)
    assert (res.figures, res.removed) == ([], [])
    assert (tmp_path / "sweep_IAE.png").read_text() == "mine"
    listed = json.loads((tmp_path / _manifest.NAME).read_text())
    assert listed["command"] == "campaign"
    assert set(listed["files"]) - {"results.parquet"} == {"conditions.json", "results.csv",
                                                          "spec.toml"}
    assert cli.main(["run", *SHORT, "--controller", "pid", "--out", str(tmp_path)]) == 2

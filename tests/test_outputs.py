"""Output folders (camt_mpc.outputs): manifest, whole replacement, foreign folders refused."""

from __future__ import annotations

import io
import json
import stat

import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.outputs import MANIFEST, check_output_dir, is_camt_result, output_folder
from camt_mpc.progress import ProgressBars


def _write(out, files):
    with output_folder(out, command=["camt-mpc", "test"]) as stage:
        for name, text in files.items():
            (stage / name).parent.mkdir(parents=True, exist_ok=True)
            (stage / name).write_text(text)


def test_manifest_lists_every_file_with_its_size(tmp_path):
    out = tmp_path / "res"
    _write(out, {"a.txt": "hello", "sub/b.csv": "1,2\n"})
    man = json.loads((out / MANIFEST).read_text())
    assert man["tool"] == "camt-mpc" and man["command"] == ["camt-mpc", "test"]
    assert man["version"] and man["created_utc"].endswith("+00:00")
    assert man["files"] == [{"path": "a.txt", "bytes": 5}, {"path": "sub/b.csv", "bytes": 4}]
    assert is_camt_result(out)
    assert stat.S_IMODE(out.stat().st_mode) & 0o055  # not a private 0700 folder
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_rerun_replaces_the_previous_result_as_a_whole(tmp_path):
    out = tmp_path / "res"
    _write(out, {"old_only.txt": "x", "common.txt": "old"})
    _write(out, {"common.txt": "new"})
    assert sorted(p.name for p in out.iterdir()) == ["common.txt", MANIFEST]
    assert (out / "common.txt").read_text() == "new"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_failure_leaves_the_old_result_untouched(tmp_path):
    out = tmp_path / "res"
    _write(out, {"keep.txt": "keep"})
    with pytest.raises(RuntimeError), output_folder(out) as stage:
        (stage / "partial.txt").write_text("half")
        raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", MANIFEST]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_foreign_folder_refused_unless_force(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(ConfigError, match="--force"):
        _write(out, {"a.txt": "a"})
    assert (out / "thesis.tex").read_text() == "precious"
    check_output_dir(out, force=True)
    with output_folder(out, force=True) as stage:
        (stage / "a.txt").write_text("a")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", MANIFEST]
    (tmp_path / "empty").mkdir()
    check_output_dir(tmp_path / "empty")  # an empty folder is fine


def test_path_through_a_file_and_working_folder_refused(tmp_path, monkeypatch):
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(ConfigError, match="is a file"):
        check_output_dir(f / "sub")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="working folder"):
        check_output_dir(".", force=True)


def test_progress_bars_draw_only_when_enabled():
    buf = io.StringIO()
    bars = ProgressBars(enabled=True, stream=buf)
    for f in (0.0, 0.5, 1.0):
        bars.reporter("run A", f)
    cb = bars.counter("campaign")
    cb(1, 2)
    cb(2, 2)
    bars.close()
    text = buf.getvalue()
    assert "run A" in text and "100%" in text and "campaign" in text
    quiet = io.StringIO()
    ProgressBars(stream=quiet).reporter("x", 0.5)  # StringIO is not a terminal
    ProgressBars(enabled=False, stream=quiet).fraction("y")(0.5)
    assert quiet.getvalue() == ""


def test_bench_replay_reports_progress(paper_problem):
    import numpy as np
    from conftest import X0_ERR

    from camt_mpc.study.bench import run_bench

    xs = X0_ERR / np.array([50.0, 5.0, 0.01])
    seen: list[tuple[int, int]] = []
    res = run_bench(paper_problem, [(xs, np.zeros((1, 3)))] * 2, paths=["reference"],
                    progress=lambda done, total: seen.append((done, total)))
    assert res["n_problems"] == 2 and seen == [(0, 2), (1, 2), (2, 2)]

"""The benches' shared input handling: fuzz.py --merge with a damaged result file, the workspace check."""
from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
import _workspace  # noqa: E402
import fuzz  # noqa: E402


def test_fuzz_merge_reads_good_rows_and_names_a_damaged_file(tmp_path, capsys):
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"harnesses": [{"name": "rsi_xml", "execs": 5}]}))
    assert fuzz._old_rows(str(good)) == [{"name": "rsi_xml", "execs": 5}]
    for text in ('{"harnesses": [{"name": "rsi', '[1, 2]', '{"harnesses": 3}'):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        assert fuzz._old_rows(str(bad)) == []
        assert f"{bad} is damaged" in capsys.readouterr().err


def test_fuzz_table_prints_an_unmeasured_figure_as_a_dash():
    assert fuzz._cell(None, 6) == "     -"
    assert fuzz._cell(12, 6) == "    12"


def test_workspace_check_names_the_fix(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))                 # no roslaunch anywhere
    assert _workspace.workspace_problem() == "roslaunch is not on PATH"
    try:
        _workspace.require_workspace("bench/x.py")
    except SystemExit as e:
        assert "bench/x.py: roslaunch is not on PATH: run `source .ws/devel/setup.bash` first" in str(e)
    else:
        raise AssertionError("require_workspace did not exit")

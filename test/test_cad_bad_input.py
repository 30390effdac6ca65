"""Bad mate and STEP input (issue 25 item 6): duplicate mate labels, a text file named .step, and STEP reader
failures that name the entity and its line."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.exceptions import CadImportError
from etasl_ros_control.nodes.cad_to_task import run

CAD = Path(__file__).resolve().parents[1] / "config" / "cad"


def _line_of(text: str, needle: str, nth: int = 0) -> int:
    starts = [m.start() for m in re.finditer(re.escape(needle), text)]
    return text.count("\n", 0, starts[nth]) + 1


def test_duplicate_mate_label_in_a_neutral_file_names_both_lines(tmp_path, capsys):
    text = (CAD / "box_corner.mates.yaml").read_text()
    assert "name: Coincident2" in text
    bad = tmp_path / "dup.mates.yaml"
    bad.write_text(text.replace("name: Coincident2", "name: Coincident1"))
    with pytest.raises(CadImportError) as e:
        read_mates(bad)
    second = _line_of(bad.read_text(), "name: Coincident1", 1)
    first = _line_of(bad.read_text(), "name: Coincident1", 0)
    assert e.value.line == second and f"first on line {first}" in e.value.reason
    assert run([str(bad), "-o", str(tmp_path / "t.py")]) == 2
    assert f"{bad}:{second}: mate label 'Coincident1' given twice" in capsys.readouterr().err
    assert not (tmp_path / "t.py").exists()


def test_duplicate_mate_label_in_an_exporter_file(tmp_path):
    lines = (CAD / "pegbar_calc.txt").read_text().splitlines(keepends=True)
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Concentric2 "))
    lines[k] = lines[k].replace("Concentric2 ", "Concentric1 ", 1)
    lines[k + 1] = lines[k + 1].replace("Concentric2 ", "Concentric1 ", 1)
    bad = tmp_path / "dup_calc.txt"
    bad.write_text("".join(lines))
    with pytest.raises(CadImportError, match="mate label 'Concentric1' given twice") as e:
        read_mates(bad)
    assert e.value.line == k + 1


@pytest.mark.parametrize("text", ["hello world\nthis is a text file\n", "", "\n\n# notes\nISO-10303-21;\n",
                                  "solid cube\n  facet normal 0 0 1\n"])
def test_a_text_file_named_step_is_not_a_step_file(tmp_path, capsys, text):
    bad = tmp_path / "notes.step"
    bad.write_text(text)
    assert run([str(bad), "-o", str(tmp_path / "t.py")]) == 2
    err = capsys.readouterr().err
    assert "not a STEP file" in err and "statement without" not in err
    assert re.search(rf"{re.escape(str(bad))}:\d+: ", err)


def test_step_syntax_errors_name_the_entity_and_line(tmp_path):
    lines = (CAD / "hinge.step").read_text().splitlines(keepends=True)
    k = next(i for i, ln in enumerate(lines) if "CARTESIAN_POINT" in ln)
    eid = lines[k].split("=")[0].strip()
    broken = lines[:k] + [lines[k].replace(",(", ",(,", 1)] + lines[k + 1:]
    bad = tmp_path / "broken.step"
    bad.write_text("".join(broken))
    with pytest.raises(CadImportError) as e:
        read_mates(bad)
    assert e.value.line == k + 1 and f"entity {eid} CARTESIAN_POINT" in e.value.reason
    # a truncated entity (no ';' before the end of the file)
    cut = tmp_path / "cut.step"
    cut.write_text("".join(lines[:k]) + lines[k].rstrip().rstrip(";"))
    with pytest.raises(CadImportError) as e:
        read_mates(cut)
    assert e.value.line == k + 1 and f"entity {eid} CARTESIAN_POINT" in e.value.reason


def test_step_part_errors_name_the_product_entity(tmp_path):
    from etasl_ros_control.cad.readers import step_reader
    text = (CAD / "hinge.step").read_text()
    names: dict = {}
    step_reader.check_step_syntax("hinge.step", text, names)
    line, ent = names["door"]
    assert ent.split()[1] in ("PRODUCT", "NEXT_ASSEMBLY_USAGE_OCCURRENCE")
    assert f"{ent.split()[0]} =" in text.splitlines()[line - 1]

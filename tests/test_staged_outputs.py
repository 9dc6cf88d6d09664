"""Files a command writes go in all or nothing, together with its knowledge-base write: a file
that cannot be replaced, or a refusal inside the block, puts back every file as it was."""

from __future__ import annotations

from pathlib import Path

import pytest

from semrob import demo
from semrob.cli_common import staged_outputs
from semrob.errors import ValidationError
from semrob.staging import part_path, staged_for, write_whole


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.suffix in (".part", ".kept"))


def test_files_and_the_block_succeed_together(tmp_path):
    model, rules = tmp_path / "model.json", tmp_path / "rules.pl"
    model.write_text("old model")
    for own in ("model.json.orig", "model.json.part", "rules.pl.part"):  # never touched
        (tmp_path / own).write_text("the user's own")
    with staged_outputs({model: "new model", rules: b"new rules"}):
        # Inside the block (where the knowledge base is written) the files are in place.
        assert model.read_text() == "new model" and rules.read_bytes() == b"new rules"
    assert model.read_text() == "new model"
    assert _leftovers(tmp_path) == ["model.json.part", "rules.pl.part"]
    for own in ("model.json.orig", "model.json.part", "rules.pl.part"):
        assert (tmp_path / own).read_text() == "the user's own"


def test_a_file_written_whole_leaves_no_part_when_writing_fails(tmp_path):
    target = tmp_path / "model.json"
    (tmp_path / "model.json.part").write_text("the user's own")
    write_whole(target, b"new")
    assert target.read_bytes() == b"new"
    (tmp_path / "folder").mkdir()
    with pytest.raises(IsADirectoryError) as error:
        write_whole(tmp_path / "folder", b"a folder cannot be replaced by a file")
    assert error.value.filename == str(tmp_path / "folder")  # not its hidden part
    assert _leftovers(tmp_path) == ["model.json.part"]
    assert (tmp_path / "model.json.part").read_text() == "the user's own"


def test_the_demo_takes_its_own_staged_files_as_its_own_but_no_part_of_the_users(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / demo.STAMP).write_text("")
    part = part_path(run / "rules.pl")  # left by a demo that was cut off
    part.write_text("half")
    assert staged_for(part.name) == "rules.pl" and staged_for("rules.pl.part") is None
    demo.prepare(run)
    (run / "rules.pl.part").write_text("the user's own")
    with pytest.raises(ValidationError, match="rules.pl.part"):
        demo.prepare(run)


def test_a_refusal_inside_the_block_puts_every_file_back(tmp_path):
    model, rules = tmp_path / "model.json", tmp_path / "rules.pl"
    model.write_text("old model")
    with pytest.raises(RuntimeError, match="graph refused"):
        with staged_outputs({model: "new model", rules: "new rules"}):
            raise RuntimeError("graph refused")
    assert model.read_text() == "old model" and not rules.exists()
    assert _leftovers(tmp_path) == []


def test_a_file_that_cannot_be_replaced_puts_back_those_moved_before_it(tmp_path, monkeypatch):
    model, rules = tmp_path / "model.json", tmp_path / "rules.pl"
    model.write_text("old model")
    rules.write_text("old rules")
    replace = Path.replace

    def failing(self, target):  # as an immutable file (chattr +i) refuses, even to root
        if Path(target) == rules:
            raise PermissionError(1, "Operation not permitted")
        return replace(self, target)
    monkeypatch.setattr(Path, "replace", failing)
    ran = []
    with pytest.raises(OSError) as error:
        with staged_outputs({model: "new model", rules: "new rules"}):
            ran.append(True)
    monkeypatch.undo()
    assert error.value.filename == str(rules) and ran == []
    assert model.read_text() == "old model" and rules.read_text() == "old rules"
    assert _leftovers(tmp_path) == []

"""Shared fixtures. Real inputs come from ../shared (never copied into the repository)."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SEMROB_SHARED", REPO.parent / "shared"))
KNOWROB = SHARED / "knowrob"


def one_error_line(result: subprocess.CompletedProcess, *words: str) -> str:
    """Assert a command failed as every semrob command must: exit 1 (2 for a usage error, as
    click has it), no traceback, one ``semrob: error:`` line holding every word; the line."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode in (1, 2) and len(lines) == 1, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr and lines[0].startswith("semrob: error: ")
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def fingerprint(*paths: Path) -> list[str]:
    """A hash per file ("folder", "absent" otherwise), to check outputs were left alone."""
    return [hashlib.sha1(p.read_bytes()).hexdigest() if p.is_file() else
            "folder" if p.is_dir() else "absent" for p in paths]


def learned_kb(root: Path, demonstration: Path) -> dict[str, Path]:
    """A knowledge base (``root/kb``) with a model learned from one demonstration stored as
    graph "kitchen", and the model and rules files."""
    kb, model, rules = root / "kb", root / "model.json", root / "rules.pl"
    assert semrob_cli("init", kb=kb).returncode == 0
    done = semrob_cli("activity", "learn", str(demonstration), "--out", str(model), "--rules",
                      str(rules), "--store", "kitchen", kb=kb)
    assert done.returncode == 0, done.stderr
    return {"root": root, "kb": kb, "model": model, "rules": rules}


def shared_file(*parts: str) -> Path:
    """A test input from ../shared; the suite fails loudly when it is missing."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.fail(f"test input missing: {path} (set SEMROB_SHARED to the shared folder)")
    return path


@pytest.fixture(scope="session")
def knowrob_owl() -> Path:
    return shared_file("knowrob", "knowrob.owl")


@pytest.fixture(scope="session")
def cy101_dir() -> Path:
    return shared_file("datasets", "cy101")


@pytest.fixture(scope="session")
def subsumption_rows() -> list[tuple[str, str, bool]]:
    path = shared_file("knowrob", "knowrob_subsumption.tsv")
    rows = []
    for line in path.read_text().splitlines()[1:]:
        sub, sup, expected = line.split("\t")
        rows.append((sub, sup, expected == "true"))
    return rows


def semrob_cli(*args: str, kb: Path | None = None, input: str | None = None,
               env: dict | None = None) -> subprocess.CompletedProcess:
    """Run the real ``semrob`` console script in a child process."""
    full_env = dict(os.environ)
    full_env.pop("SEMROB_KB", None)
    if env:
        full_env.update(env)
    exe = Path(sys.executable).with_name("semrob")
    cmd = [str(exe)] + (["--kb", str(kb)] if kb is not None else []) + list(args)
    return subprocess.run(cmd, capture_output=True, text=True, input=input, env=full_env,
                          timeout=300)


@pytest.fixture(scope="module")
def memory_kb():
    """An in-memory knowledge base holding semrob's ontology, shared by a test module."""
    from semrob.kb.knowledge_base import KnowledgeBase
    kb = KnowledgeBase.in_memory()
    kb.load_semrob_ontology()
    yield kb
    kb.close()


@pytest.fixture()
def kb_dir(tmp_path: Path) -> Path:
    """A fresh on-disk knowledge base holding semrob's ontology, created through the CLI."""
    path = tmp_path / "kb"
    result = semrob_cli("init", kb=path)
    assert result.returncode == 0, result.stderr
    return path

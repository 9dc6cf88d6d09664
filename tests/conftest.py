"""Shared fixtures. Real inputs come from ../shared (never copied into the repository)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SEMROB_SHARED", REPO.parent / "shared"))
KNOWROB = SHARED / "knowrob"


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

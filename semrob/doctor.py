"""``semrob doctor``: the versions of everything semrob runs on, and how to fix what is missing."""

from __future__ import annotations

import platform
import re
import shutil
import subprocess
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

WEKA_JAR = "/usr/share/java/weka.jar"


@dataclass(frozen=True)
class Check:
    """One component: its version, or None with the command that installs it."""

    name: str
    version: str | None
    fix: str
    required: bool = True


def _command_version(cmd: list[str], pattern: str) -> str | None:
    exe = shutil.which(cmd[0])
    if exe is None:
        return None
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    m = re.search(pattern, out.stdout + out.stderr)
    return m.group(1) if m else (out.stdout + out.stderr).strip().splitlines()[0]


def _package(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def checks() -> list[Check]:
    """Every component semrob needs, checked on this machine."""
    pip = "pip install"
    return [
        Check("Python", platform.python_version(), "install Python 3.11 or newer"),
        Check("SWI-Prolog", _command_version(["swipl", "--version"], r"version (\S+)"),
              "apt-get install swi-prolog-nox"),
        Check("pyswip", _package("pyswip"), f"{pip} pyswip"),
        Check("Java", _command_version(["java", "-version"], r'version "([^"]+)"'),
              "apt-get install openjdk-17-jre-headless"),
        Check("pyoxigraph", _package("pyoxigraph"), f"{pip} pyoxigraph"),
        Check("owlready2", _package("owlready2"), f"{pip} owlready2"),
        Check("rdflib", _package("rdflib"), f"{pip} rdflib"),
        Check("numpy", _package("numpy"), f"{pip} numpy"),
        Check("scipy", _package("scipy"), f"{pip} scipy"),
        Check("scikit-learn", _package("scikit-learn"), f"{pip} scikit-learn"),
        Check("OpenCV", _package("opencv-python-headless") or _package("opencv-python"),
              f"{pip} opencv-python-headless"),
        Check("matplotlib", _package("matplotlib"), f"{pip} matplotlib"),
        Check("click", _package("click"), f"{pip} click"),
        Check("rich", _package("rich"), f"{pip} rich"),
        # Weka's J48 is the reference the tests and benchmarks compare C4.5 with; semrob itself
        # never runs it.
        Check("Weka", "installed" if Path(WEKA_JAR).is_file() else None,
              "apt-get install weka (the J48 reference of the tests and benchmarks)",
              required=False),
    ]

"""``semrob doctor``: the versions of everything semrob runs on, and how to fix what is missing."""

from __future__ import annotations

import os
import platform
import re
import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from importlib import metadata, util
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


def _weka_version(jar: str = WEKA_JAR) -> str | None:
    """Weka's version as its own ``weka.core.Version`` prints it (the jar run for real), else
    as the jar's file name gives it (Debian's weka.jar links to weka-3.6.14.jar); None when
    there is no jar."""
    if not Path(jar).is_file():
        return None
    if shutil.which("java") is not None:
        try:
            done = subprocess.run(["java", "-cp", jar, "weka.core.Version"], capture_output=True,
                                  text=True, timeout=30)
            m = re.match(r"\s*(\d+(?:\.\d+)+)\s", done.stdout) if done.returncode == 0 else None
        except (OSError, subprocess.TimeoutExpired):
            m = None
        if m:
            return m.group(1)
    m = re.search(r"(\d+(?:\.\d+)+)\.jar$", Path(jar).resolve().name)
    return m.group(1) if m else "installed"


def _hermit_version() -> str | None:
    """HermiT's version, when it runs as ``semrob reason`` runs it: the HermiT.jar owlready2
    ships, started by ``java`` on PATH with owlready2's class path. Started for real (its
    ``--version``, a fraction of a second); owlready2 is found, not imported, as the reasoner
    worker keeps it out of semrob's own process. The version is the jar's manifest's (HermiT's
    ``--version`` prints none)."""
    spec = util.find_spec("owlready2")
    java = shutil.which("java")
    if spec is None or spec.origin is None or java is None:
        return None
    folder = Path(spec.origin).parent / "hermit"
    jar = folder / "HermiT.jar"
    try:
        done = subprocess.run([java, "-cp", os.pathsep.join([str(folder), str(jar)]),
                               "org.semanticweb.HermiT.cli.CommandLine", "--version"],
                              capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if done.returncode != 0 or "HermiT" not in done.stdout:
        return None
    try:
        with zipfile.ZipFile(jar) as z:
            manifest = z.read("META-INF/MANIFEST.MF").decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return "installed"
    m = re.search(r"^Implementation-Version:\s*(\S+)", manifest, re.MULTILINE)
    return m.group(1) if m else "installed"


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
        Check("numba", _package("numba"), f"{pip} numba"),
        Check("OpenCV", _package("opencv-python-headless") or _package("opencv-python"),
              f"{pip} opencv-python-headless"),
        Check("matplotlib", _package("matplotlib"), f"{pip} matplotlib"),
        Check("click", _package("click"), f"{pip} click"),
        Check("rich", _package("rich"), f"{pip} rich"),
        # `semrob reason`: owlready2's HermiT.jar run by Java (both listed above).
        Check("HermiT", _hermit_version(),
              f"{pip} owlready2 (it ships HermiT.jar) and apt-get install "
              "openjdk-17-jre-headless (HermiT runs on Java)"),
        # Weka's J48 is the reference the tests and benchmarks compare C4.5 with; semrob itself
        # never runs it.
        Check("Weka", _weka_version(),
              "apt-get install weka (the J48 reference of the tests and benchmarks)",
              required=False),
    ]

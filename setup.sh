#!/bin/sh
# One entry point for a fresh Debian machine:
#   ./setup.sh demo   install everything semrob needs, then run `semrob demo`
#   ./setup.sh test   install everything semrob needs, then run the whole test suite
# Debian packages: SWI-Prolog (pyswip's engine), Java 17 (HermiT), Python venv support; for the
# tests also Chromium and its driver, in which the web page's tests run.
set -eu
cd "$(dirname "$0")"
VENV=${SEMROB_VENV:-.venv}

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

install() {
    packages="swi-prolog-nox openjdk-17-jre-headless weka python3 python3-venv python3-pip $*"
    missing=""
    for p in $packages; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing="$missing $p"
    done
    if [ -n "$missing" ]; then
        as_root apt-get update -qq
        as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing
    fi
    python=${PYTHON:-python3}
    [ -x "$VENV/bin/python" ] || "$python" -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip
    "$VENV/bin/python" -m pip install -q -e ".[test]"
}

case "${1:-}" in
    demo) install; exec "$VENV/bin/semrob" demo ;;
    test) install chromium chromium-driver; exec "$VENV/bin/python" -m pytest -q -p no:cacheprovider tests ;;
    *) echo "usage: ./setup.sh demo|test" >&2; exit 2 ;;
esac

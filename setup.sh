#!/usr/bin/env bash
# Set up liggghts_drum on a Debian machine: the Debian liggghts binary (without recommends, which
# would pull in ParaView) and the package in a virtualenv at .venv. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")"

if ! command -v liggghts >/dev/null 2>&1 || ! command -v mpirun >/dev/null 2>&1; then
    pkgs="liggghts openmpi-bin"
    if [ "$(id -u)" -eq 0 ]; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        sudo apt-get update -qq
        sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs
    else
        echo "error: liggghts is not installed; run: sudo apt-get install --no-install-recommends $pkgs" >&2
        exit 1
    fi
fi

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]'
echo "setup: liggghts $(command -v liggghts), liggghts_drum in .venv" >&2

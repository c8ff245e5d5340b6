#!/usr/bin/env bash
# Set up liggghts_drum on a Debian machine: the Debian liggghts binary (without recommends, which
# would pull in ParaView) and the package in a virtualenv at .venv. Safe to run again.
#   ./setup.sh                  what the package and CI need
#   ./setup.sh --with-paraview  also ParaView and Xvfb (~440 MB) for the README screenshot and
#                               the test that reads our .pvd series with ParaView's own reader
#   ./setup.sh --with-clients   also OVITO and VTK's Python readers in .venv-clients (~600 MB), for
#                               the test that reads our series with them (tests/integration/test_paraview_runs.py)
set -euo pipefail
cd "$(dirname "$0")"

pkgs="liggghts openmpi-bin"
need=0
clients=0
if ! command -v liggghts >/dev/null 2>&1 || ! command -v mpirun >/dev/null 2>&1; then need=1; fi
for arg in "$@"; do
    case "$arg" in
        --with-paraview)
            pkgs="$pkgs paraview xvfb"
            if ! command -v pvbatch >/dev/null 2>&1 || ! command -v xvfb-run >/dev/null 2>&1; then need=1; fi ;;
        --with-clients) clients=1 ;;
        *) echo "error: setup.sh: argument '$arg' — allowed: --with-paraview, --with-clients" >&2; exit 2 ;;
    esac
done

if [ "$need" -eq 1 ]; then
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
# constraints.txt: the versions the tests were run with, so a new release cannot break CI unseen
.venv/bin/python -m pip install -q --disable-pip-version-check -c constraints.txt -e '.[test]'
if [ "$clients" -eq 1 ]; then
    # the versions the clients test last passed with; a venv of their own (OVITO pulls in Qt)
    [ -x .venv-clients/bin/python ] || python3 -m venv .venv-clients
    .venv-clients/bin/python -m pip install -q --disable-pip-version-check ovito==3.17.2 vtk==9.7.2
fi
echo "setup: liggghts $(command -v liggghts), liggghts_drum in .venv" >&2

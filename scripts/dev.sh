#!/usr/bin/env bash
# One entry point for the README's two commands.
#   bash scripts/dev.sh sim [bt-nao sim flags]   set up, then run the main job
#   bash scripts/dev.sh test [pytest args]       set up, then lint and run the whole test suite
# Set-up is idempotent: a virtual environment in .venv with the project installed editable, plus
# the few system packages the tests need (installed only when missing).
set -euo pipefail
cd "$(dirname "$0")/.."

python=${PYTHON:-python3.11}
command -v "$python" >/dev/null || python=python3

setup() {
    bash scripts/system-packages.sh
    if [ ! -x .venv/bin/python ]; then
        "$python" -m venv .venv
    fi
    # A stamp keeps repeated runs fast; it is redone whenever pyproject.toml changes.
    if [ ! -f .venv/.installed ] || [ pyproject.toml -nt .venv/.installed ]; then
        .venv/bin/python -m pip install -q --upgrade pip
        .venv/bin/python -m pip install -q -e ".[test]"
        touch .venv/.installed
    fi
}

cmd=${1:-}
shift || true
case "$cmd" in
    sim)
        setup
        exec .venv/bin/bt-nao sim "$@"
        ;;
    test)
        setup
        .venv/bin/ruff check .
        set +e
        .venv/bin/python -m pytest -n 2 --maxschedchunk 1 "$@"
        rc=$?
        set -e
        # pytest's 5 means it collected no test: a suite that ran nothing has failed.
        if [ "$rc" -eq 5 ]; then echo "no tests were collected" >&2; exit 1; fi
        exit "$rc"
        ;;
    *)
        echo "usage: bash scripts/dev.sh {sim|test} [args...]" >&2
        exit 2
        ;;
esac

#!/usr/bin/env bash
# Set up .venv if needed, then lint and run the test suite.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
"$VENV/bin/ruff" check .
exec "$VENV/bin/python" -m pytest -q -n 2 --dist loadgroup "$@"

# Sourced by the project's commands: make sure .venv at the project root exists and holds
# the project (from pyproject.toml, with the dev extra); reinstall when pyproject.toml changes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
STAMP="$VENV/.bbmujoco-installed"
PYTHON="${PYTHON:-python3.11}"
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
if [ ! -x "$VENV/bin/python" ]; then
  echo "setting up $VENV ..." >&2
  "$PYTHON" -m venv "$VENV"
fi
if [ ! -f "$STAMP" ] || [ "$ROOT/pyproject.toml" -nt "$STAMP" ]; then
  "$VENV/bin/python" -m pip install --quiet --upgrade pip >&2
  "$VENV/bin/python" -m pip install --quiet -e "$ROOT[dev]" >&2
  touch "$STAMP"
fi
# Offscreen rendering on a machine without a display: Mesa's EGL.
if [ -z "${MUJOCO_GL:-}" ] && [ -z "${DISPLAY:-}" ]; then
  export MUJOCO_GL=egl
fi

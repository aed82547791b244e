#!/usr/bin/env bash
# The main job: set up .venv if needed and reproduce the study into runs/study (or "$@").
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
exec "$VENV/bin/bbmujoco" reproduce --out runs/study "$@"

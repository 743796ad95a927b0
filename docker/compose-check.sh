#!/usr/bin/env bash
# `make compose-check`: the image built offline (docker/build-offline.sh), then compose.yaml
# as a user runs it: the one-shot plan and calibration, then the stack in real time for
# $TANKGUARD_CHECK_SECONDS (40) of the guarded task, stopped as Ctrl-C would, and its recording
# judged by `tankguard info --verdict`: the task's progress, the robot's reflexes, the lost
# packets (the robot-server's last line), the tanks' interventions. TANKGUARD_MODE=lockstep
# runs the loop in lock-step instead of real time; TANKGUARD_COMPOSE_OVER names files to lay
# over compose.yaml (docker/compose.human.yaml: the demo's chest in the path).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${TANKGUARD_CHECK_SECONDS:-40}
compose=(docker-compose -f docker/compose.yaml)
for over in ${TANKGUARD_COMPOSE_OVER:-}; do
    compose+=(-f "$over")
done
python=${PYTHON:-.venv/bin/python}

started=$(date +%s)
./docker/build-offline.sh
echo "compose-check: image built in $(( $(date +%s) - started )) s"

mkdir -p recordings
rm -f recordings/compose.mcap
trap '"${compose[@]}" down >/dev/null 2>&1 || true' EXIT
planning=$(date +%s)
"${compose[@]}" up --no-build --detach
plan=$("${compose[@]}" ps -q plan)
if [ "$(docker wait "$plan")" != 0 ]; then
    "${compose[@]}" logs plan
    echo "compose-check: the plan service failed" >&2
    exit 1
fi
echo "compose-check: planned and calibrated in $(( $(date +%s) - planning )) s; running ${seconds} s"
sleep "$seconds"
"${compose[@]}" stop --timeout 20
"${compose[@]}" logs --no-color robot-server controller recorder | tail -n 40
"$python" -m tankguard.cli info --verdict recordings/compose.mcap

#!/usr/bin/env bash
# PrairieLearn's external-grader entry point (externalGradingOptions.entrypoint in info.json).
# PrairieLearn runs it as root in the grader image with /grade/student (the submitted files),
# /grade/tests (the question's tests/), /grade/serverFilesCourse (listed folders of the course
# repository) and /grade/data/data.json, and reads /grade/results/results.json.
#
# `quatlab autograde` (server/autograde.py) does the work, exactly as for Gradescope: the
# student's cases (seed = HMAC of the course secret and the variant), the student's code in a
# sandbox, one process per function, then grading; the grader alone writes results.json.
# Outside PrairieLearn: GRADE_DIR=/tmp/grade ./run.sh  (see the README).
set -euo pipefail

GRADE="${GRADE_DIR:-/grade}"
QUATLAB_PYTHON="${QUATLAB_PYTHON:-/opt/quatlab/bin/python}"   # the Dockerfile's install
# The course secret: baked into a private image (/etc/quatlab), else from the course repository.
SECRET="${QUATLAB_SECRET_FILE:-/etc/quatlab/course_secret}"
[[ -e "$SECRET" ]] || SECRET="$GRADE/serverFilesCourse/quatlab/course_secret"
mkdir -p "$GRADE/results"
# What PrairieLearn mounted for the grader is the grader's alone: root only, before any student code runs.
chmod -R go-rwx "$GRADE/serverFilesCourse" "$GRADE/tests" "$GRADE/data" 2>/dev/null || true

status=0
(cd / && "$QUATLAB_PYTHON" -m quatlab autograde --format prairielearn \
  --submission "$GRADE/student" --metadata "$GRADE/data/data.json" --results "$GRADE/results/results.json" \
  --exercises "$GRADE/tests/exercises.json" --secret-file "$SECRET") || status=$?
if [[ ! -s "$GRADE/results/results.json" ]]; then
  printf '{"gradable": false, "score": 0, "message": "The autograder stopped unexpectedly (exit status %s); tell the course staff.", "tests": []}\n' \
    "$status" >"$GRADE/results/results.json"
fi

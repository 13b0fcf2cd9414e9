#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image (Ubuntu).
# The zip holds run_autograder, setup.sh, exercises.json, QuatLab's wheel (quatlab-*.whl, built
# from a checkout with `python3 -m pip wheel --no-deps -w . PATH/TO/quatlab`) and, optionally,
# course_secret (else one is made here: every image build then gives new cases; keep the file to
# keep them across rebuilds).
set -euo pipefail
SOURCE="${SOURCE:-/autograder/source}"
apt-get update && apt-get install -y python3 python3-pip python3-venv g++
# Student code runs as this user: no home, no shell, no groups, nothing of QuatLab readable.
id -u quatlab-student >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin quatlab-student
python3 -m venv /opt/quatlab
/opt/quatlab/bin/pip install "$SOURCE"/quatlab-*.whl
# QuatLab (the reference answers) and the autograder's files: root only. The student's Python is
# the system's /usr/bin/python3, which needs neither.
chmod -R go-rwx /opt/quatlab "$SOURCE"
install -d -m 700 /etc/quatlab
if [[ -s "$SOURCE/course_secret" ]]; then
  install -m 600 "$SOURCE/course_secret" /etc/quatlab/course_secret
else
  (umask 077 && head -c 32 /dev/urandom | base64 >/etc/quatlab/course_secret)   # never printed
fi

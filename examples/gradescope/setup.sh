#!/usr/bin/env bash
# Gradescope runs this once when it builds the autograder image (Ubuntu).
# Option A (shown): install QuatLab in the image, so run_autograder starts a server of its own.
# Option B: skip this and set QUATLAB_URL in run_autograder to a QuatLab server you host.
set -euo pipefail
apt-get update && apt-get install -y python3 python3-pip python3-venv g++
python3 -m venv /opt/quatlab
/opt/quatlab/bin/pip install /autograder/source/quatlab   # a copy of this repository in the zip
ln -sf /opt/quatlab/bin/quatlab /usr/local/bin/quatlab

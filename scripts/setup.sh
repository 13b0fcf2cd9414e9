#!/usr/bin/env bash
# The one list of what QuatLab needs outside Python, by name. Each make target names
# the requirements it needs (Makefile: SERVE_NEEDS, TEST_NEEDS); tests ask for them by
# the same names (tests/conftest.py: need("nginx")), and a fast test checks that every
# name a test asks for is one `make test` installs.
#   scripts/setup.sh NAME...         install what is missing (apt as root; else say what to run)
#   scripts/setup.sh --check NAME    exit 0 if NAME is there, 1 if not (installs nothing)
#   scripts/setup.sh --names         the known names, one a line
set -euo pipefail

# name: "apt packages|what it is for"
declare -A NEEDS=(
  [venv]="python3-venv|Python's venv, for .venv"
  [egl]="libegl1 libegl-mesa0 libgl1-mesa-dri|Mesa's EGL, the server-side renderer"
  [chromium]="chromium|Debian's Chromium, the browser tests"
  [cxx]="g++|g++, the C++ submissions of the autograder"
  [python3]="python3|/usr/bin/python3, the student's Python in the autograder tests"
  [redis]="redis-server|redis-server, rooms shared across processes"
  [nginx]="nginx|nginx, the documented reverse proxy (deploy/nginx.conf)"
  [setpriv]="util-linux|setpriv, to run quatlab check's tests without privileges"
  [ip]="iproute2|ip (iproute2), the lecture hall's network namespace in the tests"
)
packages() { echo "${NEEDS[$1]%%|*}"; }
purpose() { echo "${NEEDS[$1]#*|}"; }

have() {
  case "$1" in
    venv) python3 -c 'import ensurepip, venv' >/dev/null 2>&1 ;;
    egl) ldconfig -p 2>/dev/null | grep -q 'libEGL\.so\.1' && ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa\.so\.0' ;;
    chromium) { [ -n "${QUATLAB_CHROMIUM:-}" ] && [ -x "$QUATLAB_CHROMIUM" ]; } || [ -x /usr/bin/chromium ] \
                || command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 ;;
    cxx) command -v c++ >/dev/null 2>&1 ;;
    python3) [ -x /usr/bin/python3 ] ;;
    redis) command -v redis-server >/dev/null 2>&1 ;;
    nginx) [ -x /usr/sbin/nginx ] || command -v nginx >/dev/null 2>&1 ;;
    setpriv) command -v setpriv >/dev/null 2>&1 ;;
    ip) command -v ip >/dev/null 2>&1 ;;
  esac
}

known() { [ -n "${NEEDS[$1]+x}" ] || { echo "setup.sh: unknown requirement '$1' (known: ${!NEEDS[*]})" >&2; exit 2; }; }

case "${1:-}" in
  --names) printf '%s\n' "${!NEEDS[@]}" | sort; exit 0 ;;
  --check) known "${2:?--check NAME}"; have "$2"; exit ;;
esac

missing=() why=()
for want in "$@"; do
  known "$want"
  have "$want" || { missing+=($(packages "$want")); why+=("$(purpose "$want")"); }
done

[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "Installing system packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  exit 0
fi

{
  echo "QuatLab needs these system packages, which are not installed:"
  echo "    ${missing[*]}"
  echo "for:"
  printf '    %s\n' "${why[@]}"
  echo "Install them, then run the command again:"
  echo "    sudo apt-get install ${missing[*]}"
  echo "(Set QUATLAB_CHROMIUM=/path/to/chromium to use a Chromium installed elsewhere.)"
} >&2
exit 1

#!/usr/bin/env bash
# Installs what QuatLab needs outside Python: Mesa's EGL (the renderer) and,
# for the test suite, Debian's Chromium (the browser tests). As root it uses
# apt; otherwise it says exactly what to install and stops.
#   scripts/setup.sh egl        # make serve
#   scripts/setup.sh egl chromium cxx redis  # make test (g++: the C++ example autograder;
#                                             redis-server: rooms shared across processes)
set -euo pipefail

missing=()
have_egl() { ldconfig -p 2>/dev/null | grep -q 'libEGL\.so\.1' && ldconfig -p 2>/dev/null | grep -q 'libEGL_mesa\.so\.0'; }
have_chromium() { [ -n "${QUATLAB_CHROMIUM:-}" ] && [ -x "$QUATLAB_CHROMIUM" ] || command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; }
have_cxx() { command -v c++ >/dev/null 2>&1; }
have_redis() { command -v redis-server >/dev/null 2>&1; }
have_venv() { python3 -c 'import ensurepip, venv' >/dev/null 2>&1; }

for want in "$@"; do
  case "$want" in
    egl) have_egl || missing+=(libegl1 libegl-mesa0 libgl1-mesa-dri) ;;
    chromium) have_chromium || missing+=(chromium) ;;
    venv) have_venv || missing+=(python3-venv) ;;
    cxx) have_cxx || missing+=(g++); [ -x /usr/bin/python3 ] || missing+=(python3) ;;  # python3: the student's, in the autograder tests
    redis) have_redis || missing+=(redis-server) ;;
    *) echo "setup.sh: unknown requirement '$want'" >&2; exit 2 ;;
  esac
done

[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "Installing system packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  exit 0
fi

cat >&2 <<MSG
QuatLab needs these system packages, which are not installed:
    ${missing[*]}
Install them, then run the command again:
    sudo apt-get install ${missing[*]}
(Mesa's EGL is for the server-side renderer; Chromium is for the browser tests;
 g++ builds the C++ submission of the example autograder; redis-server is for the
 tests of rooms shared across processes.
 Set QUATLAB_CHROMIUM=/path/to/chromium to use a Chromium installed elsewhere.)
MSG
exit 1

#!/bin/sh
# Install the AVR toolchain and simavr that the firmware build and the
# firmware-in-the-loop tests need (Debian/Ubuntu packages). Idempotent: quiet
# and quick when everything is present. Runs apt-get as root (CI), or through
# sudo when available.
set -eu

# xvfb: a virtual display for the live-plot window test (tests/operator/test_liveplot.py)
# chromium: the HTML report viewed in a real headless browser (tests/analysis/test_report_browser.py)
PACKAGES="make gcc gcc-avr avr-libc binutils-avr arduino-core-avr arduino-mk simavr libsimavr-dev libelf-dev xvfb chromium"

missing=""
for p in $PACKAGES; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done

if [ -z "$missing" ]; then
    exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
    SUDO=""
elif command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
else
    echo "install-avr.sh: missing packages:$missing; run as root or install sudo" >&2
    exit 1
fi

echo "install-avr.sh: installing$missing" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null

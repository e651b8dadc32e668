#!/bin/sh
# The report's browser test renders the page in Debian's chromium. This installs it when it is
# missing (as root, or through passwordless sudo), so that the README's test command passes on a
# fresh machine by itself. It changes nothing where chromium is already there.
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" = 0 ]; then
    SUDO=""
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO="sudo -n"
else
    echo "tests/browser.sh: chromium is missing and this user cannot install it; install Debian's chromium package" >&2
    exit 1
fi
echo "tests/browser.sh: installing Debian's chromium for the report's browser test" >&2
if ! { $SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q chromium; } >/dev/null; then
    echo "tests/browser.sh: apt-get could not install chromium" >&2
    exit 1
fi

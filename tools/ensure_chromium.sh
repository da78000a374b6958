#!/usr/bin/env sh
# Make a headless Chromium available for the browser test of the HTML report: install
# Debian's chromium with apt when it is missing and we are root.
# Elsewhere it only says what is missing; the browser test then skips and says why.
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing chromium (apt) for the browser test of the HTML report"
    export DEBIAN_FRONTEND=noninteractive
    (apt-get install -y -q chromium >/dev/null 2>&1 \
        || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q chromium >/dev/null 2>&1; }) \
        || echo "could not install chromium: the browser test of the HTML report will skip"
else
    echo "chromium missing (install Debian's chromium package): the browser test of the HTML report will skip"
fi
exit 0

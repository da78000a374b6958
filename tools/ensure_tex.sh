#!/usr/bin/env sh
# Make pdflatex and pdftotext available for the LaTeX export tests: install Debian's
# texlive-latex-base and poppler-utils with apt when they are missing and we are root.
# Elsewhere it only says what is missing; those tests then skip and say why.
if command -v pdflatex >/dev/null 2>&1 && command -v pdftotext >/dev/null 2>&1; then
    exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing texlive-latex-base and poppler-utils (apt) for the LaTeX export tests"
    export DEBIAN_FRONTEND=noninteractive
    (apt-get install -y -q --no-install-recommends texlive-latex-base poppler-utils >/dev/null 2>&1 \
        || { apt-get update -q >/dev/null 2>&1 \
             && apt-get install -y -q --no-install-recommends texlive-latex-base poppler-utils >/dev/null 2>&1; }) \
        || echo "could not install texlive-latex-base/poppler-utils: the LaTeX export tests will skip"
else
    echo "pdflatex/pdftotext missing (install texlive-latex-base and poppler-utils): the LaTeX export tests will skip"
fi
exit 0

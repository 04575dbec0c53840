#!/usr/bin/env bash
# Headless Chromium for the catalogue page test (tests/test_catalogue_browser.py): Debian's
# `chromium` package. Idempotent: returns at once when a chromium binary is already on PATH.
set -euo pipefail
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  echo "chromium present: $(chromium --version 2>/dev/null || chromium-browser --version 2>/dev/null || echo unknown)"
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "no apt-get: cannot install chromium; the browser test will skip" >&2
  exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo -n"; else
    echo "not root and no sudo: cannot install chromium; the browser test will skip" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
# Only refresh the package lists when the candidate is unknown (keeps re-runs quick).
if ! apt-cache policy chromium 2>/dev/null | grep -q 'Candidate: [0-9]'; then
  $SUDO apt-get update -qq
fi
$SUDO apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
echo "chromium installed: $(chromium --version 2>/dev/null || echo unknown)"

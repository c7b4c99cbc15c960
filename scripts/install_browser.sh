#!/usr/bin/env bash
# Debian's chromium and chromium-driver for the browser tests of `vidcolor app` (tests/test_app_browser.py).
# Installs them as root where apt-get exists; anywhere else it says why and exits 0: those tests then skip.
set -uo pipefail
if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then
  echo "browser: $(chromium --version 2>/dev/null | head -1) and chromedriver found"
  exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
  echo "browser: chromium / chromedriver not found and cannot apt-get install them here (needs root on Debian):" \
       "the app's browser tests will be skipped"
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
if apt-get update -qq && apt-get install -y -qq chromium chromium-driver >/dev/null; then
  echo "browser: installed $(chromium --version 2>/dev/null | head -1)"
else
  echo "browser: apt-get install chromium chromium-driver failed: the app's browser tests will be skipped"
fi
exit 0

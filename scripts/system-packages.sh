#!/usr/bin/env bash
# System packages the project needs, installed only when missing (Debian; needs root or sudo).
set -euo pipefail
need=()
command -v javac >/dev/null || need+=(default-jdk-headless)
[ -x /usr/bin/chromium ] || need+=(chromium)  # the dashboard's browser test (Playwright drives it; never `playwright install`)
command -v dot >/dev/null || need+=(graphviz)  # bt-nao tree show --format svg|png
if [ ${#need[@]} -gt 0 ]; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}"
fi

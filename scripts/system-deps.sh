#!/usr/bin/env bash
# Debian packages for headless rendering (EGL with Mesa's software renderer) and for the report's
# browser test (headless Chromium and its WebDriver).  Installs only what is missing, and only when it
# can (root with apt-get); otherwise says what to install and carries on: everything but video
# rendering and that one test works without them.
set -u
need=()
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 chromium chromium-driver; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
else
  echo "note: video rendering and the report test need: apt-get install ${need[*]}" >&2
fi
exit 0

#!/usr/bin/env bash
# Debian packages for headless rendering (EGL with Mesa's software renderer), for the report's
# browser test (headless Chromium and its WebDriver) and for the viewer's test (a virtual X display,
# Xvfb, whose -fbdir screen file is the screenshot).  Installs only what is missing, and only when it
# can (root with apt-get); otherwise says what to install and carries on: everything but video
# rendering and those tests works without them.
set -u
need=()
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 chromium chromium-driver xvfb; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
else
  echo "note: video rendering, the report test and the viewer test need: apt-get install ${need[*]}" >&2
fi
exit 0

#!/usr/bin/env bash
# Mesa's EGL for VTK's off-screen rendering (thermogis view --screenshot, the reports' 3-D
# pictures) on a machine without display or GPU: the PyPI vtk wheel (>= 9.4) loads libEGL at run
# time and Mesa's software rasteriser (llvmpipe) draws. Installs the Debian packages when missing;
# elsewhere it only says what is needed.
set -euo pipefail
command -v dpkg-query >/dev/null || {
  echo "render-deps: not Debian; VTK needs an EGL (or OSMesa) library for off-screen pictures"
  exit 0
}
bash "$(dirname "${BASH_SOURCE[0]}")/apt-ensure.sh" render-deps libegl1 libegl-mesa0 libgl1-mesa-dri

#!/usr/bin/env bash
# vins_run must not load OpenCV's image codecs at start (image_file.h: they bring ~120 shared
# libraries and 0.1 CPU s of loading); they are opened when a file first needs them.
set -eo pipefail
bin="$1"
if ldd "$bin" | grep -q 'libopencv_imgcodecs'; then
  echo "FAIL: $bin loads libopencv_imgcodecs at start:"
  ldd "$bin" | grep 'libopencv_imgcodecs'
  exit 1
fi
echo "PASS: $bin loads $(ldd "$bin" | wc -l) shared libraries at start, not the image codecs"

#!/usr/bin/env bash
# vins_run must not load OpenCV's image codecs at start (image_file.h: they bring ~120 shared
# libraries and 0.1 CPU s of loading); they are opened when a file first needs them.
#   check_no_image_codecs.sh <vins_run> [emulator command...]
# With an emulator (a cross build: qemu-aarch64-static -L <root>) the target's own loader lists
# the libraries, as ldd does natively (ldd runs the loader with LD_TRACE_LOADED_OBJECTS set).
set -eo pipefail
bin="$1"
shift
if [[ $# -gt 0 ]]; then
  libs="$(LD_TRACE_LOADED_OBJECTS=1 "$@" "$bin")"
else
  libs="$(ldd "$bin")"
fi
[[ -n "$libs" ]] || { echo "FAIL: no library list for $bin"; exit 1; }
if grep -q 'libopencv_imgcodecs' <<<"$libs"; then
  echo "FAIL: $bin loads libopencv_imgcodecs at start:"
  grep 'libopencv_imgcodecs' <<<"$libs"
  exit 1
fi
echo "PASS: $bin loads $(wc -l <<<"$libs") shared libraries at start, not the image codecs"

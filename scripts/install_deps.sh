#!/usr/bin/env bash
# Installs what building and testing `vins` needs on Debian 12, and nothing that is already there.
#
#   scripts/install_deps.sh [--core-only] [--viewer] [--fuzz] [--arm64 DIR] [--venv DIR]
#   (--viewer adds rviz, Xvfb and ImageMagick for make rviz-check; --fuzz adds clang and its
#   libFuzzer and sanitizer runtimes for make fuzz / make long; --arm64 adds the arm64 cross
#   compiler and qemu, and makes in DIR an arm64 root with the core's libraries, for
#   make test-arm64: CI needs none of them)
#
# Idempotent: a package already installed is skipped, and apt is not touched at all when nothing
# is missing. Works as root or through sudo. Python tools from PyPI (evo, used by the evaluation,
# with its own numpy and SciPy at pinned versions) go into a virtual environment created from
# Debian's /usr/bin/python3 (default: build/venv), never into the pyenv python that may come first
# on PATH (it has no catkin_pkg and breaks catkin).
set -eo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv_dir="${here}/build/venv"
core_only=0
viewer=0
fuzz=0
arm64_root=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --core-only) core_only=1 ;;
    --viewer) viewer=1 ;;
    --fuzz) fuzz=1 ;;
    --arm64) arm64_root="$2"; shift ;;
    --venv) venv_dir="$2"; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "install_deps.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

# Debian's own tools first: a pyenv python3 earlier on PATH breaks catkin and colcon.
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"

core_pkgs=(
  build-essential cmake pkg-config git
  libeigen3-dev libceres-dev libsuitesparse-dev libgoogle-glog-dev
  libopencv-dev libopencv-contrib-dev libtcmalloc-minimal4
  libgtest-dev libgmock-dev
  python3 python3-venv python3-numpy python3-yaml
)
# The python3-*-msgs / -srvs packages are the Python modules of every message and service type the
# nodes use: without them `rostopic echo /vins_estimator/odometry` cannot load the message class
# and `rosservice call /pose_graph/save_map` cannot load std_srvs/Empty (test/ros_tools checks it).
ros_pkgs=(
  catkin ros-core-dev ros-cmake-modules
  libroscpp-dev librosbag-dev libtf2-ros-dev libcv-bridge-dev libimage-transport-dev
  libstd-msgs-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  libvisualization-msgs-dev libstd-srvs-dev
  rosbash python3-roslaunch python3-rosbag python3-rostopic python3-rosnode python3-rosservice
  python3-std-msgs python3-geometry-msgs python3-sensor-msgs python3-nav-msgs
  python3-visualization-msgs python3-tf2-msgs python3-std-srvs
  colcon python3-colcon-ros python3-colcon-cmake python3-colcon-bash
  python3-colcon-test-result python3-colcon-package-selection
)
pkgs=("${core_pkgs[@]}")
[[ $core_only -eq 1 ]] || pkgs+=("${ros_pkgs[@]}")
if [[ $viewer -eq 1 ]]; then pkgs+=(rviz xvfb imagemagick); fi
# Debian's clang does not pull in compiler-rt (libclang_rt.fuzzer, .asan, .ubsan): add it.
if [[ $fuzz -eq 1 ]]; then pkgs+=(clang libclang-rt-14-dev); fi
# arm64 (make test-arm64): the cross compiler, the user-mode emulator that runs the tests, and
# mmdebstrap, which makes the arm64 root below.
if [[ -n "$arm64_root" ]]; then pkgs+=(g++-aarch64-linux-gnu qemu-user-static mmdebstrap); fi

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -gt 0 ]]; then
  if [[ $(id -u) -eq 0 ]]; then
    sudo_cmd=()
  elif command -v sudo >/dev/null 2>&1; then
    sudo_cmd=(sudo)
  else
    echo "install_deps.sh: missing packages (${missing[*]}) and neither root nor sudo is available." >&2
    exit 1
  fi
  echo "install_deps.sh: installing ${#missing[@]} Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq || {
    echo "install_deps.sh: 'apt-get update' failed: is Debian's package mirror reachable?" >&2; exit 1; }
  if ! "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/tmp/vins_apt.log 2>&1; then
    tail -n 20 /tmp/vins_apt.log >&2
    for p in "${missing[@]}"; do
      apt-cache policy "$p" 2>/dev/null | grep -q 'Candidate: (none)\|^$' && \
        echo "install_deps.sh: package '$p' cannot be had from the configured apt sources." >&2
      [[ -z "$(apt-cache policy "$p" 2>/dev/null)" ]] && \
        echo "install_deps.sh: package '$p' is unknown to apt." >&2
    done
    echo "install_deps.sh: apt-get install failed (full log: /tmp/vins_apt.log)." >&2
    exit 1
  fi
else
  echo "install_deps.sh: all ${#pkgs[@]} Debian packages present."
fi

# The arm64 root: the core's libraries (core_pkgs' lib* packages) and the C/C++ runtime headers,
# Debian's arm64 packages from the host's apt sources, only extracted (no arm64 code runs; the
# host's own apt cannot hold libopencv-dev for two architectures). Made again only when the
# package list changes. Extracting runs no maintainer scripts, so the update-alternatives links
# to the BLAS and LAPACK libraries are made here (the provider Debian ranks first among those
# apt brought), as the providers' scripts would.
if [[ -n "$arm64_root" ]]; then
  arm64_pkgs=(libc6-dev libstdc++-12-dev)
  for p in "${core_pkgs[@]}"; do [[ "$p" == lib* ]] && arm64_pkgs+=("$p"); done
  arm64_list="${arm64_pkgs[*]}"
  if [[ "$(cat "${arm64_root}/.vins_packages" 2>/dev/null)" != "$arm64_list" ]]; then
    echo "install_deps.sh: making the arm64 root ${arm64_root}: ${arm64_list}"
    rm -rf "${arm64_root}"
    mkdir -p "$(dirname "${arm64_root}")"
    arm64_root="$(cd "$(dirname "${arm64_root}")" && pwd)/$(basename "${arm64_root}")"
    sources=(/etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources)
    mirrors=()
    for f in "${sources[@]}"; do [[ -s "$f" ]] && mirrors+=("$f"); done
    if ! mmdebstrap --quiet --variant=extract --architectures=arm64 \
        --include="$(tr ' ' ',' <<<"$arm64_list")" bookworm "${arm64_root}" "${mirrors[@]}" \
        >/tmp/vins_arm64_root.log 2>&1; then
      tail -n 20 /tmp/vins_arm64_root.log >&2
      echo "install_deps.sh: mmdebstrap failed (full log: /tmp/vins_arm64_root.log)." >&2
      exit 1
    fi
    # Links to absolute paths (libm.so -> /lib/aarch64-linux-gnu/libm.so.6) would reach the
    # host's files: made relative, inside the root.
    while IFS= read -r link; do
      target="$(readlink "$link")"
      ln -sfn "$(realpath -sm --relative-to="$(dirname "$link")" "${arm64_root}${target}")" "$link"
    done < <(find "${arm64_root}/usr" "${arm64_root}/lib" -type l -lname '/*')
    lib="${arm64_root}/usr/lib/aarch64-linux-gnu"
    for name in blas lapack; do
      for dir in openblas-pthread atlas "$name"; do
        [[ -e "${lib}/${dir}/lib${name}.so.3" ]] || continue
        for so in "lib${name}.so.3" "lib${name}.so"; do
          [[ -e "${lib}/${dir}/${so}" ]] && ln -sfn "${dir}/${so}" "${lib}/${so}"
        done
        break
      done
    done
    echo "$arm64_list" >"${arm64_root}/.vins_packages"
  else
    echo "install_deps.sh: arm64 root ${arm64_root} present."
  fi
fi

# PyPI tools into the project's virtual environment (Debian's python, system site packages
# visible so that Debian's rosbag, rospy and message modules are usable there too). evo and
# everything it imports go into the venv itself (--ignore-installed), numpy and SciPy at pinned
# versions: otherwise pip keeps whatever of them Debian has (with python3-scipy installed it kept
# SciPy 1.10 and took numpy 1.26), and the evaluation would run on a different numeric stack on
# every machine. The check after the install (and on every run) imports what the evaluation
# imports and fails loudly when the venv is not the pinned one.
py_pins=(evo==1.38.1 numpy==2.4.6 scipy==1.17.1)
venv_check() {  # prints what is wrong with the venv; exit 0 when nothing is
  "${venv_dir}/bin/python" - "${venv_dir}" "${py_pins[@]}" <<'PYEOF'
import importlib
import importlib.metadata as md
import os
import sys

venv = os.path.realpath(sys.argv[1]) + os.sep
problems = []
for pin in sys.argv[2:]:
    name, want = pin.split("==")
    try:
        have = md.version(name)
    except md.PackageNotFoundError:
        have = "missing"
    if have != want:
        problems.append(f"{name} {have} (pinned {want})")
for module in ("numpy", "scipy", "evo"):
    try:
        where = os.path.realpath(importlib.import_module(module).__file__)
    except Exception as e:  # noqa: BLE001  (any import failure means a broken venv)
        problems.append(f"import {module}: {e}")
        continue
    if not where.startswith(venv):
        problems.append(f"{module} comes from {where}, not from the venv")
try:
    import evo.core.metrics  # noqa: F401
    import evo.core.trajectory  # noqa: F401
    import matplotlib  # noqa: F401
    import scipy.spatial.transform  # noqa: F401
except Exception as e:  # noqa: BLE001
    problems.append(f"evo does not import: {e}")
print("; ".join(problems))
sys.exit(1 if problems else 0)
PYEOF
}
if [[ ! -x "${venv_dir}/bin/python" ]]; then
  /usr/bin/python3 -m venv --system-site-packages "${venv_dir}"
  need_py=1 why="new venv"
elif why=$(venv_check 2>&1); then
  need_py=0
else
  need_py=1
fi
if [[ $need_py -eq 0 ]]; then
  echo "install_deps.sh: python tools present in ${venv_dir}."
else
  echo "install_deps.sh: installing into ${venv_dir}: ${py_pins[*]} (${why:-venv check failed})"
  "${venv_dir}/bin/python" -m pip install -q --disable-pip-version-check --ignore-installed \
    "${py_pins[@]}" || {
    echo "install_deps.sh: pip could not install ${py_pins[*]} (is PyPI reachable?)." >&2; exit 1; }
  why=$(venv_check 2>&1) || {
    echo "install_deps.sh: the venv ${venv_dir} is not usable after the install: ${why}" >&2; exit 1; }
fi

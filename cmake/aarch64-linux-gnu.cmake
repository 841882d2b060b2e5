# Cross build for 64-bit ARM Linux (Jetson, Raspberry Pi 4/5, ...) with Debian's cross compiler
# (g++-aarch64-linux-gnu), against an arm64 root file system holding the -dev packages (with
# the links update-alternatives makes, libblas.so.3 and liblapack.so.3, and no link to an
# absolute path: scripts/install_deps.sh --arm64 DIR makes such a root):
#
#   cmake -S . -B build/arm64/core -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake \
#         -DVINS_ARM64_SYSROOT=<dir> -DVINS_BUILD_ROS=OFF
#
# scripts/test_arm64.sh runs the tests under qemu-aarch64-static, which ctest puts in front of
# every test program (CMAKE_CROSSCOMPILING_EMULATOR; gtest_discover_tests uses it too).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(VINS_ARM64_SYSROOT "" CACHE PATH "arm64 root file system with the -dev packages")
if(NOT VINS_ARM64_SYSROOT OR NOT EXISTS "${VINS_ARM64_SYSROOT}/usr/include")
  message(FATAL_ERROR "VINS_ARM64_SYSROOT ('${VINS_ARM64_SYSROOT}') is not an arm64 root file "
                      "system (scripts/install_deps.sh --arm64 DIR makes one)")
endif()
# try_compile projects run this file again: hand them the root.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES VINS_ARM64_SYSROOT)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_SYSROOT "${VINS_ARM64_SYSROOT}")

# Libraries, headers and CMake packages from the root only; programs (the host's tools) from here.
set(CMAKE_FIND_ROOT_PATH "${VINS_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# Test programs run through the user-mode emulator with the root as the guest's file system.
find_program(VINS_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
if(VINS_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR "${VINS_QEMU_AARCH64};-L;${VINS_ARM64_SYSROOT}")
endif()

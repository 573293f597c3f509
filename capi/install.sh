#!/usr/bin/env bash
# Builds the slim C library (the model and its C ABI only: --no-default-features) and installs
# it for host codes:
#   PREFIX/include/gtab.h, gtab.hpp (C++17 wrapper), gtab.f90 (Fortran module source)
#   PREFIX/lib/libgtab.so.X.Y.Z with its SONAME link libgtab.so.<ABI> and libgtab.so
#   PREFIX/lib/libgtab.a
#   PREFIX/lib/pkgconfig/gtab.pc                  (pkg-config --cflags --libs gtab)
#   PREFIX/lib/cmake/gtab/gtabConfig.cmake(+Version) (find_package(gtab): gtab::gtab, gtab::gtab_static)
# The pkg-config and CMake files locate the prefix from their own place, so the tree can be moved.
#
# Usage: capi/install.sh [--prefix DIR] [--serial] [--no-build]
#   --prefix DIR  where to install (default /usr/local)
#   --serial      build without the `parallel` feature (no rayon; gtab_predict_batch is serial)
#   --no-build    install what the last build left in the target directory
# The build goes to $CARGO_TARGET_DIR (default: target/) under the release profile.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
prefix=/usr/local
features=(--features parallel)
build=1
while [ $# -gt 0 ]; do
  case "$1" in
    --prefix) prefix="$2"; shift 2 ;;
    --prefix=*) prefix="${1#--prefix=}"; shift ;;
    --serial) features=(); shift ;;
    --no-build) build=0; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "capi/install.sh: unknown argument \`$1\` (see --help)" >&2; exit 2 ;;
  esac
done
cargo="${CARGO:-cargo}"
target="${CARGO_TARGET_DIR:-$root/target}"
case "$target" in /*) ;; *) target="$root/$target" ;; esac
if [ "$build" = 1 ]; then
  (cd "$root" && "$cargo" build --release --lib --no-default-features "${features[@]}")
fi
out="$target/release"
for f in libgtab.a libgtab.so; do
  [ -f "$out/$f" ] || { echo "capi/install.sh: $out/$f is missing (build first)" >&2; exit 1; }
done

version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$root/Cargo.toml" | head -n1)"
major="${version%%.*}"
rest="${version#*.}"
minor="${rest%%.*}"
if [ "$major" = 0 ]; then abi="0.$minor"; else abi="$major"; fi
soname="libgtab.so.$abi"
if command -v readelf >/dev/null 2>&1; then
  got="$(readelf -d "$out/libgtab.so" | sed -n 's/.*Library soname: \[\(.*\)\].*/\1/p')"
  [ "$got" = "$soname" ] || { echo "capi/install.sh: $out/libgtab.so has SONAME \`$got\`, expected $soname" >&2; exit 1; }
fi

lib="$prefix/lib"
mkdir -p "$prefix/include" "$lib/pkgconfig" "$lib/cmake/gtab"
install -m 644 "$root/include/gtab.h" "$root/include/gtab.hpp" "$root/include/gtab.f90" "$prefix/include/"
install -m 644 "$out/libgtab.a" "$lib/libgtab.a"
install -m 755 "$out/libgtab.so" "$lib/libgtab.so.$version"
ln -sfn "libgtab.so.$version" "$lib/$soname"
ln -sfn "$soname" "$lib/libgtab.so"

cat > "$lib/pkgconfig/gtab.pc" <<PC
prefix=\${pcfiledir}/../..
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: gtab
Description: G-TAB breakup model of cohesive aggregates in turbulence (Yao & Capecelatro, JFM 911 A10, 2021)
Version: $version
Libs: -L\${libdir} -lgtab
Libs.private: -lpthread -ldl -lm
Cflags: -I\${includedir}
PC

cat > "$lib/cmake/gtab/gtabConfig.cmake" <<CM
# find_package(gtab): imported targets gtab::gtab (shared) and gtab::gtab_static.
include(CMakeFindDependencyMacro)
find_dependency(Threads)
get_filename_component(_gtab_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
set(gtab_VERSION "$version")
set(gtab_INCLUDE_DIRS "\${_gtab_prefix}/include")
if(NOT TARGET gtab::gtab)
  add_library(gtab::gtab SHARED IMPORTED)
  set_target_properties(gtab::gtab PROPERTIES
    IMPORTED_LOCATION "\${_gtab_prefix}/lib/libgtab.so.$version"
    IMPORTED_SONAME "$soname"
    INTERFACE_INCLUDE_DIRECTORIES "\${_gtab_prefix}/include")
endif()
if(NOT TARGET gtab::gtab_static)
  add_library(gtab::gtab_static STATIC IMPORTED)
  set_target_properties(gtab::gtab_static PROPERTIES
    IMPORTED_LOCATION "\${_gtab_prefix}/lib/libgtab.a"
    INTERFACE_INCLUDE_DIRECTORIES "\${_gtab_prefix}/include"
    INTERFACE_LINK_LIBRARIES "Threads::Threads;\${CMAKE_DL_LIBS};m")
endif()
unset(_gtab_prefix)
CM

cat > "$lib/cmake/gtab/gtabConfigVersion.cmake" <<CV
# Compatible: the same ABI (major version; major and minor while the major version is 0) and
# at least the version asked for.
set(PACKAGE_VERSION "$version")
set(PACKAGE_VERSION_COMPATIBLE FALSE)
if(NOT PACKAGE_FIND_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
elseif(NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION
   AND PACKAGE_FIND_VERSION_MAJOR STREQUAL "$major"
   AND ("$major" STREQUAL "0" AND PACKAGE_FIND_VERSION_MINOR STREQUAL "$minor" OR NOT "$major" STREQUAL "0"))
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
CV
echo "installed gtab $version ($soname) under $prefix"

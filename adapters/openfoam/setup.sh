#!/usr/bin/env bash
# Makes a build environment for OpenFOAM function objects and cloud models against Debian's
# binary OpenFOAM v1912 (packages openfoam, libopenfoam, openfoam-examples), which ships neither
# headers nor wmake:
#   1. installs the three packages where simpleFoam is missing (apt-get, as root);
#   2. fetches the matching Debian source package with a private deb-src list (the system's
#      apt configuration is left as it is), from the mirror the system's apt already uses;
#   3. extracts etc/ bin/ wmake/ src/, points platforms/<arch>/lib at Debian's /usr/lib, builds
#      wmake's tools and the lnInclude trees of the libraries the adapter compiles against.
# Usage: adapters/openfoam/setup.sh [DIR]   (default: target/openfoam). Prints the project dir.
# Afterwards: source DIR/env.sh; then wmake works.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
dir="${1:-$root/target/openfoam}"
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
log="$dir/setup.log"
: > "$log"

if ! command -v simpleFoam >/dev/null 2>&1 || [ ! -d /usr/share/doc/openfoam-examples/examples ]; then
  echo "== apt-get install openfoam libopenfoam openfoam-examples" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >>"$log" 2>&1
  apt-get install -y -qq --no-install-recommends openfoam libopenfoam openfoam-examples >>"$log" 2>&1
fi
version="$(dpkg-query -W -f '${source:Version}' openfoam)"
upstream="${version%%-*}"          # 1912.200626
project="$dir/OpenFOAM-v${upstream%%.*}"

if [ ! -f "$project/.gtab-ready" ]; then
  # The source package of the installed version, from the system's own Debian mirror.
  uri="$(sed -n 's/^URIs: *\(\S*\/debian\)$/\1/p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -n1)"
  [ -n "$uri" ] || uri="$(sed -n 's/^deb \(\[[^]]*\] \)\?\(\S*\/debian\) .*/\2/p' /etc/apt/sources.list 2>/dev/null | head -n1)"
  [ -n "$uri" ] || { echo "setup.sh: no Debian mirror found in the apt configuration" >&2; exit 1; }
  suite="$(. /etc/os-release && echo "$VERSION_CODENAME")"
  apt_dir="$dir/apt"
  mkdir -p "$apt_dir/lists/partial" "$apt_dir/archives/partial"
  echo "deb-src $uri $suite main" > "$apt_dir/sources.list"
  opts=(-o "Dir::Etc::SourceList=$apt_dir/sources.list" -o "Dir::Etc::SourceParts=/nonexistent"
        -o "Dir::State::Lists=$apt_dir/lists" -o "Dir::Cache::Archives=$apt_dir/archives")
  echo "== apt-get source openfoam=$version (private deb-src list)" >&2
  apt-get "${opts[@]}" update -qq >>"$log" 2>&1
  (cd "$dir" && apt-get "${opts[@]}" source --download-only "openfoam=$version" >>"$log" 2>&1)
  orig="$(ls "$dir"/openfoam_"$upstream".orig.tar.* | head -n1)"
  rm -rf "$project" && mkdir -p "$project"
  echo "== extracting etc bin wmake src from $(basename "$orig")" >&2
  tar -xf "$orig" -C "$project" --strip-components=1 --wildcards \
    '*/etc' '*/bin' '*/wmake' '*/src' >>"$log" 2>&1
  # Debian's patches to the same tree (some touch headers of the installed libraries).
  deb="$(ls "$dir"/openfoam_"$version".debian.tar.* 2>/dev/null | head -n1 || true)"
  if [ -n "$deb" ]; then
    tar -xf "$deb" -C "$dir"
    if [ -f "$dir/debian/patches/series" ]; then
      while read -r p; do
        case "$p" in ''|'#'*) continue ;; esac
        patch -d "$project" -p1 -s -f --no-backup-if-mismatch < "$dir/debian/patches/${p%% *}" >>"$log" 2>&1 || true
      done < "$dir/debian/patches/series"
    fi
  fi
  touch "$project/.gtab-ready"
fi

cat > "$dir/env.sh" <<ENV
# The OpenFOAM build environment made by adapters/openfoam/setup.sh.
export FOAM_INST_DIR="$dir"
set +u
. "$project/etc/bashrc" WM_PROJECT_DIR="$project" WM_MPLIB=SYSTEMOPENMPI >/dev/null 2>&1 || true
set -u 2>/dev/null || true
# Debian's binaries and libraries stand for the platform tree.
export FOAM_USER_LIBBIN="$dir/user/lib"
export FOAM_USER_APPBIN="$dir/user/bin"
export LD_LIBRARY_PATH="$dir/user/lib:\${LD_LIBRARY_PATH:-}"
ENV
# shellcheck disable=SC1091
. "$dir/env.sh"
platform="$project/platforms/$WM_OPTIONS"
if [ ! -e "$platform/lib" ]; then
  mkdir -p "$platform"
  ln -sfn /usr/lib "$platform/lib"
  ln -sfn /usr/bin "$platform/bin"
fi
mkdir -p "$dir/user/lib" "$dir/user/bin"
if [ ! -x "$project/platforms/tools/${WM_ARCH}${WM_COMPILER}/wmkdepend" ]; then
  echo "== wmake/src/Allmake" >&2
  (cd "$project/wmake/src" && ./Allmake >>"$log" 2>&1)
fi
for lib in OpenFOAM OSspecific/POSIX finiteVolume meshTools lagrangian/basic lagrangian/distributionModels \
           lagrangian/intermediate lagrangian/spray thermophysicalModels/specie thermophysicalModels/basic \
           thermophysicalModels/thermophysicalProperties thermophysicalModels/reactionThermo \
           thermophysicalModels/SLGThermo regionModels/regionModel regionModels/surfaceFilmModels \
           TurbulenceModels/turbulenceModels TurbulenceModels/compressible TurbulenceModels/incompressible \
           transportModels/compressible transportModels/incompressible dynamicMesh dynamicFvMesh sampling fileFormats surfMesh triSurface ODE \
           combustionModels thermophysicalModels/radiation thermophysicalModels/chemistryModel \
           thermophysicalModels/laminarFlameSpeed; do
  if [ -d "$project/src/$lib" ] && [ ! -d "$project/src/$lib/lnInclude" ]; then
    (cd "$project/src/$lib" && wmakeLnInclude -u . >>"$log" 2>&1) || (cd "$project/src/$lib" && wmakeLnInclude . >>"$log" 2>&1)
  fi
done
echo "$dir"

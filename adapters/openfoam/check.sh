#!/usr/bin/env bash
# The OpenFOAM adapter end to end: installs Debian's OpenFOAM v1912 and a build environment
# where missing (setup.sh), installs the slim C library (capi/install.sh), builds the adapter
# with wmake against the shared libgtab.so, runs the tutorials with OpenFOAM's own solvers for a
# few steps (the kinematic one also restarted and on 2 MPI ranks) and compares what they wrote
# with `gtab predict` and the library on the same inputs. Exits 0 only when all agree to 1e-6
# relative. What each step checks: adapters/openfoam/README.md.
# Usage: adapters/openfoam/check.sh [WORK_DIR]   (default: target/openfoam-check; the OpenFOAM
# build environment goes to target/openfoam, the slim library's build to target/capi-slim)
# Environment: GTAB_CLI (default: target/debug/gtab, rebuilt when out of date), CARGO_TARGET_DIR.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$root/target}"
case "$target" in /*) ;; *) target="$root/$target" ;; esac
work="${1:-$target/openfoam-check}"
mkdir -p "$work"
work="$(cd "$work" && pwd)"
start=$SECONDS

of_dir="$(bash "$here/setup.sh" "$target/openfoam" | tail -n1)"
echo "== OpenFOAM build environment ready ($((SECONDS - start)) s)"

# The slim library, in its own target directory (the model and the C ABI only).
prefix="$work/gtab"
CARGO_TARGET_DIR="$target/capi-slim" bash "$root/capi/install.sh" --prefix "$prefix" >/dev/null
echo "== slim libgtab installed ($((SECONDS - start)) s)"

# Without GTAB_CLI, (re)build the debug CLI: cargo is a no-op when it is current, and a stale
# binary would compare the adapters against an older CLI.
if [ -n "${GTAB_CLI:-}" ]; then
  cli="$GTAB_CLI"
else
  cli="$target/debug/gtab"
  (cd "$root" && cargo build --bin gtab)
fi

set +u
# shellcheck disable=SC1091
. "$of_dir/env.sh"
set -u
export GTAB_PREFIX="$prefix"
# Build from a copy, so that wmake's lnInclude and object trees stay out of the sources.
rm -rf "$work/src" && cp -r "$here/src" "$work/src"
for lib in gtabFields gtabCloud; do
  (cd "$work/src/$lib" && wmake libso > "$work/wmake-$lib.log" 2>&1) \
    || { tail -n 40 "$work/wmake-$lib.log"; echo "wmake $lib failed" >&2; exit 1; }
done
echo "== adapter built ($((SECONDS - start)) s)"

# One libgtab per process: both libraries need the installed libgtab.so (found through their
# rpath) and carry none of its code, so a solver loading both has one thread setting.
for so in "$FOAM_USER_LIBBIN/libgtabFunctionObjects.so" "$FOAM_USER_LIBBIN/libgtabLagrangian.so"; do
  dyn="$(readelf -d "$so")"
  grep -q "Shared library: \[libgtab.so" <<<"$dyn" \
    || { echo "$so does not link libgtab.so" >&2; exit 1; }
  grep -q "R\(UN\)\?PATH.*\[$prefix/lib\]" <<<"$dyn" \
    || { echo "$so has no rpath to $prefix/lib" >&2; exit 1; }
  # The listings are read into variables first: `cmd | grep -q` under pipefail fails when grep
  # exits at its first match before cmd has written everything (SIGPIPE), which happens under load.
  syms="$(nm -D --defined-only "$so")"
  if grep -q " gtab_" <<<"$syms"; then
    echo "$so defines gtab_ symbols itself (an embedded copy of the library)" >&2; exit 1
  fi
  deps="$(ldd "$so")"
  [ "$(grep -c 'libgtab\.so' <<<"$deps")" = 1 ] && grep -q "$prefix/lib/libgtab.so" <<<"$deps" \
    || { echo "$deps" >&2; echo "$so does not load $prefix/lib/libgtab.so" >&2; exit 1; }
done
echo "== both adapter libraries load the one $prefix/lib/libgtab.so"

status=0
bash "$here/tutorials/pitzDaily/Allrun" "$work/pitzDaily" \
  || { tail -n 30 "$work/pitzDaily/log.simpleFoam"; exit 1; }
python3 "$here/compare_fields.py" "$work/pitzDaily" "$cli" --rel 1e-6 || status=1
echo "== pitzDaily done ($((SECONDS - start)) s)"

bash "$here/tutorials/aggregateBox/Allrun" "$work/aggregateBox" \
  || { tail -n 30 "$work/aggregateBox/log.DPMFoam"; exit 1; }
python3 "$here/compare_parcels.py" "$work/aggregateBox" "$cli" --rel 1e-6 || status=1
# Restart half way: the G-TAB state is read back from the parcel fields written at 0.055.
rm -rf "$work/aggregateBoxRestart" && cp -r "$work/aggregateBox" "$work/aggregateBoxRestart"
rm -rf "$work/aggregateBoxRestart/0.11"
sed -i 's/^startFrom .*/startFrom       latestTime;/' "$work/aggregateBoxRestart/system/controlDict"
(cd "$work/aggregateBoxRestart" && DPMFoam > log.DPMFoam 2>&1) \
  || { tail -n 30 "$work/aggregateBoxRestart/log.DPMFoam"; exit 1; }
python3 "$here/compare_parcels.py" "$work/aggregateBoxRestart" "$cli" --rel 1e-6 \
  --restart-of "$work/aggregateBox" || status=1
echo "== aggregateBox done ($((SECONDS - start)) s)"

# On 2 MPI ranks (parcels cross from one processor to the other), from the start and restarted
# from the serial run's 0.055 decomposed by decomposePar: the parcels must equal the serial run's.
bash "$here/tutorials/aggregateBox/Allrun-parallel" "$work/aggregateBoxParallel" 2 \
  || { tail -n 30 "$work/aggregateBoxParallel/log.DPMFoam"; exit 1; }
python3 "$here/compare_parallel.py" "$work/aggregateBoxParallel" "$work/aggregateBox" --rel 1e-6 \
  || status=1
restart="$work/aggregateBoxParallelRestart"
rm -rf "$restart" && mkdir -p "$restart"
cp -r "$work/aggregateBox/0" "$work/aggregateBox/0.055" "$work/aggregateBox/constant" "$work/aggregateBox/system" "$restart/"
sed -i 's/^startFrom .*/startFrom       latestTime;/' "$restart/system/controlDict"
mpi=(-np 2 --oversubscribe)
[ "$(id -u)" != 0 ] || mpi+=(--allow-run-as-root)
export OMPI_MCA_btl_vader_single_copy_mechanism="${OMPI_MCA_btl_vader_single_copy_mechanism:-none}"
# The prescribed k and epsilon live in 0/ only: decompose it too.
(cd "$restart" && decomposePar -time '0,0.055' > log.decomposePar 2>&1 \
  && mpirun "${mpi[@]}" DPMFoam -parallel > log.DPMFoam 2>&1) \
  || { tail -n 30 "$restart/log.DPMFoam"; exit 1; }
python3 "$here/compare_parallel.py" "$restart" "$work/aggregateBox" --rel 1e-6 --from 0.055 || status=1
echo "== aggregateBox on 2 MPI ranks done ($((SECONDS - start)) s)"

# Instantaneous breakup and fragmentation, then a material whose breakup is delayed beyond the
# run (the oscillator advancing in the parcels' y and yDot); each replays the model's trace.
bash "$here/tutorials/aggregateSpray/Allrun" "$work/aggregateSpray" \
  || { tail -n 30 "$work/aggregateSpray/log.sprayFoam"; exit 1; }
python3 "$here/check_spray.py" "$work/aggregateSpray" "$cli" --lib "$prefix/lib/libgtab.so" --rel 1e-6 \
  || status=1
bash "$here/tutorials/aggregateSpray/Allrun" "$work/aggregateSprayDelayed" --hamaker 3e-20 \
  || { tail -n 30 "$work/aggregateSprayDelayed/log.sprayFoam"; exit 1; }
python3 "$here/check_spray.py" "$work/aggregateSprayDelayed" "$cli" --lib "$prefix/lib/libgtab.so" \
  --expect delayed --rel 1e-6 || status=1
echo "== aggregateSpray done ($((SECONDS - start)) s)"
echo "== OpenFOAM check done in $((SECONDS - start)) s"
exit $status

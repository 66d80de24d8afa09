#!/usr/bin/env bash
# The exported package (cmake/mpog_export.cmake) as another project uses it, from a temporary
# prefix only:
#  1. cmake --install BUILD --component dev --prefix TMP/prefix: the headers under
#     include/mpog/{common,hw}, the libraries, lib/cmake/mpog (config, version, targets) and
#     lib/pkgconfig/mpog.pc; nothing of the build (the source or build directory, Fast DDS, the
#     warnings target, spdlog, CLI11, toml++) in the exported interface; every installed header's
#     mpog includes name installed headers as <mpog/...>, and one unit including every installed
#     header compiles with pkg-config's flags alone;
#  2. tests/export_consumer configured with -DCMAKE_PREFIX_PATH=TMP/prefix (find_package(mpog) from
#     there, not elsewhere), built and run: it solves the two-car merge and round-trips VESC frames
#     over a mem: CAN bus, checking the results (its main.cc); find_package(mpog 0.2) is refused
#     (SameMinorVersion);
#  3. the same main.cc built with g++ $(pkg-config --cflags --libs mpog) and run.
#   tests/ops/export.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
cxx=${CXX:-g++}
tmp=$(mktemp -d /tmp/mpog-export-test.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
p="$tmp/prefix"

# 1. The package.
cmake --install "$build" --component dev --prefix "$p" >"$tmp/install.log" 2>&1 ||
  fail "cmake --install --component dev: $(cat "$tmp/install.log")"
[[ ! -e $p/bin && ! -e $p/etc ]] || fail "the dev component installed tools or configs: $(ls "$p")"
libdir=$(dirname "$(find "$p" -name mpogConfig.cmake -printf '%h')")
libdir=${libdir%/cmake}
[[ -n $libdir && -d $libdir ]] || fail "no mpogConfig.cmake under $p: $(find "$p" -maxdepth 3)"
for f in include/mpog/common/merge.h include/mpog/common/ilqr.h include/mpog/common/qmdp.h \
         include/mpog/common/belief.h include/mpog/hw/vesc.h include/mpog/hw/can_bus.h; do
  [[ -f $p/$f ]] || fail "$f is not installed"
done
for f in cmake/mpog/mpogConfig.cmake cmake/mpog/mpogConfigVersion.cmake cmake/mpog/mpogTargets.cmake \
         pkgconfig/mpog.pc libmpog_merge.a libmpog_planner.a libmpog_hw_codec.a libmpog_can_bus.a; do
  [[ -f $libdir/$f ]] || fail "${libdir#"$p"/}/$f is not installed"
done
for w in "$src" "$build" fastdds fastcdr mpog_warnings spdlog CLI11 tomlplusplus; do
  ! grep -n -F -i "$w" "$libdir"/cmake/mpog/*.cmake "$libdir/pkgconfig/mpog.pc" ||
    fail "the exported interface names $w (above)"
done
grep -qx "prefix=$p" "$libdir/pkgconfig/mpog.pc" || fail "mpog.pc: prefix is not $p: $(grep prefix= "$libdir/pkgconfig/mpog.pc")"
n=0
: >"$tmp/all.cc"
while read -r h; do
  rel=${h#"$p/include/"}
  ! grep -n '#[[:space:]]*include[[:space:]]*"' "$h" || fail "$rel includes in quotes (above)"
  while read -r inc; do
    [[ -f $p/include/$inc ]] || fail "$rel includes <$inc>, which is not installed"
  done < <(sed -n 's/^#include <\(mpog\/[^>]*\)>.*/\1/p' "$h")
  echo "#include <$rel>" >>"$tmp/all.cc"
  n=$((n + 1))
done < <(find "$p/include/mpog" -name '*.h' | sort)
[[ $n -ge 20 ]] || fail "only $n headers installed under include/mpog"
export PKG_CONFIG_PATH="$libdir/pkgconfig"
[[ $(pkg-config --modversion mpog) == "$(sed -n 's/^project(mpog VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")" ]] ||
  fail "pkg-config --modversion mpog: $(pkg-config --modversion mpog 2>&1)"
read -r -a pc_cflags < <(pkg-config --cflags mpog)
read -r -a pc_libs < <(pkg-config --libs mpog)
"$cxx" -std=c++17 -fsyntax-only "${pc_cflags[@]}" "$tmp/all.cc" 2>"$tmp/all.log" ||
  fail "a unit including every installed header does not compile: $(head -20 "$tmp/all.log")"
echo "export.sh: package ok ($n headers, ${libdir#"$p"/}/cmake/mpog, mpog.pc)"

# 2. find_package(mpog) from the prefix.
consumer="$src/tests/export_consumer"
cmake -S "$consumer" -B "$tmp/cmake-build" -G Ninja -DCMAKE_PREFIX_PATH="$p" \
  -DCMAKE_CXX_COMPILER="$cxx" >"$tmp/configure.log" 2>&1 ||
  fail "the consumer does not configure: $(tail -20 "$tmp/configure.log")"
grep -qF "consumer: mpog 0.1.0 from $libdir/cmake/mpog" "$tmp/configure.log" ||
  fail "find_package(mpog) did not take the installed package: $(grep 'consumer:' "$tmp/configure.log")"
cmake --build "$tmp/cmake-build" >"$tmp/build.log" 2>&1 ||
  fail "the consumer does not build against the package: $(grep -m5 -A3 'error' "$tmp/build.log")"
"$tmp/cmake-build/consumer" >"$tmp/run-cmake.log" 2>&1 ||
  fail "the consumer (find_package) failed: $(cat "$tmp/run-cmake.log")"
grep -qx "consumer: ok" "$tmp/run-cmake.log" || fail "the consumer printed no ok line: $(cat "$tmp/run-cmake.log")"
cmake -S "$consumer" -B "$tmp/cmake-0.2" -G Ninja -DCMAKE_PREFIX_PATH="$p" -DMPOG_WANTED=0.2 \
  -DCMAKE_CXX_COMPILER="$cxx" >"$tmp/configure-0.2.log" 2>&1 &&
  fail "find_package(mpog 0.2) accepted the installed 0.1 package"
grep -q "Could not find a configuration file for package \"mpog\" that is compatible" \
  "$tmp/configure-0.2.log" || fail "find_package(mpog 0.2): $(tail -8 "$tmp/configure-0.2.log")"
echo "export.sh: find_package ok ($(grep -c '^ok  ' "$tmp/run-cmake.log") checks passed)"

# 3. pkg-config and g++.
"$cxx" -std=c++17 "${pc_cflags[@]}" "$consumer/main.cc" -o "$tmp/consumer-pc" "${pc_libs[@]}" \
  2>"$tmp/pc-build.log" || fail "g++ \$(pkg-config --cflags --libs mpog): $(head -20 "$tmp/pc-build.log")"
"$tmp/consumer-pc" >"$tmp/run-pc.log" 2>&1 || fail "the consumer (pkg-config) failed: $(cat "$tmp/run-pc.log")"
grep -qx "consumer: ok" "$tmp/run-pc.log" || fail "the consumer printed no ok line: $(cat "$tmp/run-pc.log")"
echo "export.sh: pkg-config ok (g++ ${pc_cflags[*]} ... ${pc_libs[*]})"

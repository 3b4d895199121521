#!/usr/bin/env bash
# install_package.sh BUILD_DIR SOURCE_DIR: manitrack installed like a real package (issue 14).
#  1. cmake --install BUILD --prefix P (a fresh temporary folder); P/share/manitrack holds
#     the configs, the docs and the SDK example; no installed file names the build tree; every
#     RUNPATH is absolute or $ORIGIN-relative, with no empty entry.
#  2. The build tree is moved away (renamed, restored on exit; the test runs alone), and the
#     installed apps run from P/bin with no LD_LIBRARY_PATH, no MANITRACK_PLUGIN_PATH and no
#     path option: manitrack-plugins lists the plugins of P, manitrack-train trains a small
#     model (four real BVH files when the data are present), manitrack-synth and
#     manitrack-track track a held-out take.
#  3. The SDK example, copied from P/share/manitrack/examples, is built against P with no
#     build type (the SDK package makes it Release), its conformance tests pass (the installed
#     manitrack-plugin-check and the header-only checks), a model is trained with it through
#     --plugin-path, tracked with NO path option (the model remembers where its plugins came
#     from), then the example is installed into P and listed and used with no path option.
set -euo pipefail
BUILD=$(cd "$1" && pwd)
SOURCE=$(cd "$2" && pwd)
CHECK_RUNPATH="$SOURCE/tests/install/check_runpath.sh"
WORK=$(mktemp -d "${TMPDIR:-/tmp}/manitrack-install-test.XXXXXX")
P="$WORK/prefix"
HIDDEN="$BUILD.hidden-by-install-test-$$"
restore() {
  if [ -d "$HIDDEN" ] && [ ! -e "$BUILD" ]; then mv "$HIDDEN" "$BUILD"; fi
  rm -rf "$WORK"
}
trap restore EXIT
fail() { echo "install_package: FAILED: $*" >&2; exit 1; }
cd "$WORK"

# 1. Install and inspect.
cmake --install "$BUILD" --prefix "$P" > "$WORK/install.log" || { cat "$WORK/install.log"; fail "cmake --install"; }
for f in bin/manitrack-plugins bin/manitrack-plugin-check bin/manitrack-train bin/manitrack-track bin/manitrack-evaluate bin/manitrack-synth \
         lib/libmanitrack_sdk.so.0 lib/manitrack/plugins/liblaplacian_eigenmaps.so \
         share/manitrack/configs/default.ini share/manitrack/docs/plugins.md share/manitrack/docs/README.md \
         share/manitrack/examples/pca_embedder/CMakeLists.txt include/manitrack/sdk.hpp; do
  [ -e "$P/$f" ] || fail "the installation lacks $f"
done
bash "$CHECK_RUNPATH" "$P" || fail "an installed binary has an empty or relative RUNPATH entry"
if grep -rlF "$BUILD" "$P" > "$WORK/named.txt"; then
  cat "$WORK/named.txt"
  fail "installed files name the build tree $BUILD"
fi
readelf -d "$P/bin/manitrack-track" | grep -q 'RUNPATH.*\[\$ORIGIN/\.\./lib\]' || fail "manitrack-track's RUNPATH is not \$ORIGIN/../lib"

# 2. Hide the build tree; run the installed apps with a clean environment.
mv "$BUILD" "$HIDDEN"
run() { env -u LD_LIBRARY_PATH -u MANITRACK_PLUGIN_PATH -u MANITRACK_TRUSTED_PLUGIN_DIRS "$@"; }
run "$P/bin/manitrack-plugins" > plugins.txt 2> plugins.err || { cat plugins.err; fail "installed manitrack-plugins"; }
grep -qF "file: $P/lib/manitrack/plugins/liblaplacian_eigenmaps.so" plugins.txt || { cat plugins.txt; fail "the plugins of $P are not listed"; }
grep -qF "$P/lib/manitrack/plugins  (install prefix)" plugins.txt || { cat plugins.txt; fail "the install prefix searched is not $P"; }
[ -s plugins.err ] && { cat plugins.err; fail "manitrack-plugins warned"; }
# Trust (issue 13, point 5): a world-writable folder and a relative entry of MANITRACK_PLUGIN_PATH
# are refused with a warning, even when they hold a plugin.
mkdir -p open && cp "$P/lib/manitrack/plugins/libpca.so" open/ && chmod 0777 open
env -u LD_LIBRARY_PATH MANITRACK_PLUGIN_PATH="$WORK/open:." "$P/bin/manitrack-plugins" > trust.txt 2> trust.err \
  || { cat trust.err; fail "manitrack-plugins with refused directories"; }
grep -qF "warning: plugin directory '$WORK/open' (from MANITRACK_PLUGIN_PATH) is not searched: not trusted: '$WORK/open' is writable by everyone (mode 0777)" trust.err \
  || { cat trust.err; fail "the world-writable plugin folder was not refused with a warning"; }
grep -qF "warning: plugin directory '.' (from MANITRACK_PLUGIN_PATH) is not searched: it is a relative path" trust.err \
  || { cat trust.err; fail "the relative plugin folder was not refused with a warning"; }
grep -qF "file: $P/lib/manitrack/plugins/libpca.so" trust.txt || { cat trust.txt; fail "pca was not taken from the installation"; }

DATA="${MANITRACK_DATA:-$SOURCE/../shared/data}"
BANDAI="$DATA/bandai-namco/dataset-2/data"
if [ ! -f "$BANDAI/dataset-2_wave-right-hand_normal_003.bvh" ]; then
  echo "install_package: no motion data under $DATA: the train/track part is skipped (layout, RUNPATH, plugins and the SDK example were checked)"
  have_data=0
else
  have_data=1
  {
    echo "file,subject,activity,take"
    for act in wave-right-hand raise-up-right-hand; do
      for take in 001 002; do echo "$BANDAI/dataset-2_${act}_normal_${take}.bvh,normal,$act,$take"; done
    done
  } > manifest.csv
  SMALL=(--set data.frame_step=2 --set tracker.particles=100 --set embedder.k=10 --set embedder.subsample=1
         --set embedder.temporal_exclusion=3 --set train.readout_frame_step=1)
  run "$P/bin/manitrack-train" --config "$P/share/manitrack/configs/default.ini" --manifest manifest.csv \
      "${SMALL[@]}" --quiet --out default.mtm 2> train.err || { cat train.err; fail "installed manitrack-train"; }
  run "$P/bin/manitrack-synth" --bvh "$BANDAI/dataset-2_wave-right-hand_normal_003.bvh" --frame-step 2 --out take3 \
      > synth.out 2> synth.err || { cat synth.err; fail "installed manitrack-synth"; }
  run "$P/bin/manitrack-track" --model default.mtm --sensors take3/sensors.csv --quiet --out est.csv 2> track.err \
      || { cat track.err; fail "installed manitrack-track"; }
  frames=$(($(wc -l < take3/sensors.csv) - 1))
  rows=$(($(wc -l < est.csv) - 1))
  [ "$rows" -eq "$frames" ] && [ "$rows" -gt 50 ] || fail "manitrack-track wrote $rows rows for $frames frames"
  wave=$(grep -c ',wave-right-hand,' est.csv || true)
  [ $((wave * 10)) -gt $((rows * 6)) ] || fail "only $wave of $rows frames of a wave take classified as waving"
  echo "install_package: installed train/synth/track: $rows frames tracked, $wave classified wave-right-hand"
fi

# 3. A third-party plugin: the installed example, built against P only.
cp -r "$P/share/manitrack/examples/pca_embedder" example-src
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S example-src -B example-build -G Ninja -DCMAKE_PREFIX_PATH="$P" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF \
      "${launcher[@]}" > example-config.log 2>&1 || { cat example-config.log; fail "configuring the example against $P"; }
grep -q "^CMAKE_BUILD_TYPE:STRING=Release$" example-build/CMakeCache.txt || fail "the SDK package did not default the build type to Release"
grep -q "manitrack-sdk: no CMAKE_BUILD_TYPE given, building Release" example-config.log || fail "the Release default was not announced"
cmake --build example-build > example-build.log 2>&1 || { cat example-build.log; fail "building the example"; }
grep -q -- "-O3" example-build/compile_commands.json 2> /dev/null || grep -rq -- "-O3" example-build/build.ninja \
  || fail "the example was not compiled with -O3"
bash "$CHECK_RUNPATH" example-build/libexample_pca.so || fail "the example plugin has an empty or relative RUNPATH entry"
# The example's own tests: the SDK's conformance checks from its test program, and the installed
# manitrack-plugin-check (found in P/bin through CMAKE_PREFIX_PATH) on the library it built.
run ctest --test-dir example-build --output-on-failure > example-ctest.log 2>&1 || { cat example-ctest.log; fail "the example's conformance tests"; }
grep -q "100% tests passed, 0 tests failed out of 2" example-ctest.log \
  || { cat example-ctest.log; fail "the example's two conformance tests did not both run (manitrack-plugin-check in $P/bin?)"; }
if [ "$have_data" = 1 ]; then
  run "$P/bin/manitrack-train" --config "$P/share/manitrack/configs/default.ini" --manifest manifest.csv "${SMALL[@]}" \
      --set embedder.plugin=example_pca --plugin-path example-build --quiet --out pca.mtm 2> train-pca.err \
      || { cat train-pca.err; fail "training with the example plugin through --plugin-path"; }
  # No path option: the model's remembered directory (example-build) is the fallback.
  run "$P/bin/manitrack-track" --model pca.mtm --sensors take3/sensors.csv --quiet --out est-pca.csv 2> track-pca.err \
      || { cat track-pca.err; fail "tracking a model whose plugin came from --plugin-path, without the option"; }
  [ "$(wc -l < est-pca.csv)" -eq "$(wc -l < est.csv)" ] || fail "the example model tracked a different number of frames"
fi
cmake --install example-build --prefix "$P" > example-install.log || { cat example-install.log; fail "installing the example into $P"; }
[ -f "$P/lib/manitrack/plugins/libexample_pca.so" ] || fail "the example was not installed into $P/lib/manitrack/plugins"
bash "$CHECK_RUNPATH" "$P/lib/manitrack/plugins/libexample_pca.so" || fail "the installed example has a bad RUNPATH"
rm -rf example-build
run "$P/bin/manitrack-plugins" --name example_pca > example.txt 2>&1 || { cat example.txt; fail "the installed apps do not find the installed example"; }
grep -qF "file: $P/lib/manitrack/plugins/libexample_pca.so" example.txt || { cat example.txt; fail "example_pca listed from elsewhere"; }
if [ "$have_data" = 1 ]; then
  run "$P/bin/manitrack-track" --model pca.mtm --sensors take3/sensors.csv --quiet --out est-pca2.csv 2> track-pca2.err \
      || { cat track-pca2.err; fail "tracking with the installed example plugin"; }
  cmp -s est-pca.csv est-pca2.csv || fail "the installed example plugin tracks differently from the one it was trained with"
fi
echo "install_package: installed to $P, ran from it with the build tree moved away, built and installed the SDK example"

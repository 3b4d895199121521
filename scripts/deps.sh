# Sourced by scripts/main.sh, scripts/test.sh and .ci/run: the one list of Debian/Ubuntu
# packages manitrack needs, and a function that installs the missing ones.
#
# Why each: cmake ninja-build g++ ccache (build); libeigen3-dev (matrices); libnlopt-cxx-dev
# libnlopt-dev (bandwidth tuning); libboost-dev (Boost.DLL plugin loading, header-only)
# libboost-program-options-dev (INI + command lines) libboost-filesystem-dev (Boost.DLL paths);
# libspectra-dev (sparse eigensolver); libnanoflann-dev (kd-trees); catch2 (tests);
# libbenchmark-dev (bench/); python3-sklearn python3-scipy python3-statsmodels (test oracles);
# clang-14 libclang-rt-14-dev (libFuzzer + sanitizers for scripts/fuzz.sh).
MANITRACK_DEB_PACKAGES=(
  cmake ninja-build g++ ccache
  libeigen3-dev libnlopt-cxx-dev libnlopt-dev
  libboost-dev libboost-program-options-dev libboost-filesystem-dev
  libspectra-dev libnanoflann-dev
  catch2 libbenchmark-dev
  python3-sklearn python3-scipy python3-statsmodels
  clang-14 libclang-rt-14-dev
)

# Prints the packages of MANITRACK_DEB_PACKAGES that are not installed.
manitrack_missing_packages() {
  local p
  for p in "${MANITRACK_DEB_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || echo "$p"
  done
}

# Installs what is missing when run as root; otherwise prints the command and fails.
manitrack_ensure_packages() {
  local missing
  missing=$(manitrack_missing_packages | tr '\n' ' ')
  [ -z "${missing// /}" ] && return 0
  if [ "$(id -u)" -eq 0 ]; then
    echo "manitrack: installing missing packages: $missing"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y $missing
  else
    echo "manitrack: these packages are missing: $missing" >&2
    echo "install them with:  sudo apt-get update && sudo apt-get install -y $missing" >&2
    return 1
  fi
}

# The build directory: build/ of the clone unless MANITRACK_BUILD_DIR names another
# (e.g. a second tree for -DMANITRACK_SANITIZE=ON).
MANITRACK_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MANITRACK_BUILD_DIR="${MANITRACK_BUILD_DIR:-$MANITRACK_ROOT/build}"

# Configures and builds the whole tree (Release, Ninja, -j2 unless MANITRACK_JOBS says
# otherwise). Extra arguments go to cmake, e.g. -DMANITRACK_SANITIZE=ON.
manitrack_build() {
  cmake -S "$MANITRACK_ROOT" -B "$MANITRACK_BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
  cmake --build "$MANITRACK_BUILD_DIR" -j "${MANITRACK_JOBS:-2}"
}

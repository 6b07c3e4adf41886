#!/usr/bin/env bash
# setup.sh: installs everything atu needs on Debian 12 and builds it.
#
#   ./setup.sh              install what is missing (apt + npm), then configure and build
#   ./setup.sh --no-build   install only
#
# Idempotent and fast when nothing is missing: packages are checked with dpkg-query, the
# BlazePose models (npm @mediapipe/pose, pinned, checked by SHA-256) are fetched once into
# $ATU_DATA_DIR/models (default ~/.local/share/atu/models), and the build is incremental
# (ccache); a build also trains the default body's pose prior once into
# $ATU_DATA_DIR/models. Needs root or sudo only when packages are missing.
set -euo pipefail
cd "$(dirname "$0")"

build=1
for arg in "$@"; do
  case "$arg" in
    --no-build) build=0 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

# Build tools, libraries (one line per layer that needs them) and packaged data for tests.
packages=(
  ca-certificates build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev libfmt-dev libspdlog-dev nlohmann-json3-dev libcli11-dev
  libassimp-dev libavformat-dev libavcodec-dev libswscale-dev libavutil-dev libstb-dev libzip-dev zlib1g-dev libtinygltf-dev
  libnanoflann-dev
  libtorch-dev libopenblas0-pthread
  libxnnpack-dev libpthreadpool-dev libflatbuffers-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  assimp-testmodels opencv-doc
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done
# npm fetches the BlazePose models; Debian's npm package brings node. A machine that already
# has npm (another node install) keeps it.
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || { echo "setup.sh: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
    sudo="sudo"
  fi
  echo "setup.sh: installing ${#missing[@]} Debian packages: ${missing[*]}"
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# BlazePose .tflite files from npm, pinned by version and hash (Apache-2.0).
pose_version=0.5.1675469404
data_dir="${ATU_DATA_DIR:-${XDG_DATA_HOME:-$HOME/.local/share}/atu}"
pose_dir="$data_dir/models/mediapipe-pose-$pose_version"
if [ ! -f "$pose_dir/.complete" ]; then
  echo "setup.sh: fetching @mediapipe/pose@$pose_version (BlazePose models) into $pose_dir"
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  npm install --prefix "$tmp" --no-save --no-audit --no-fund --ignore-scripts --loglevel=error \
    "@mediapipe/pose@$pose_version" >/dev/null
  src="$tmp/node_modules/@mediapipe/pose"
  (cd "$src" && sha256sum -c --quiet) <<'SUMS'
f17bfbecadb61c3be1baa8b8d851cc6619c870a87167b32848ad20db306b9d61  pose_landmark_lite.tflite
e9a5c5cb17f736fafd4c2ec1da3b3d331d6edbe8a0d32395855aeb2cdfd64b9f  pose_landmark_full.tflite
59e42d71bcd44cbdbabc419f0ff76686595fd265419566bd4009ef703ea8e1fe  pose_landmark_heavy.tflite
a63c614bef30d35947f13be361820b1e4e3bec9cfeebf4d11216a18373108e85  pose_solution_packed_assets.data
SUMS
  mkdir -p "$pose_dir.partial"
  cp "$src"/pose_landmark_{lite,full,heavy}.tflite "$pose_dir.partial/"
  # The npm package ships the detector under this name; it is a plain .tflite.
  cp "$src/pose_solution_packed_assets.data" "$pose_dir.partial/pose_detection.tflite"
  cp "$src/package.json" "$pose_dir.partial/"
  rm -rf "$pose_dir"
  mv "$pose_dir.partial" "$pose_dir"
  touch "$pose_dir/.complete"
fi

# glTF checkers for the export tests (three.js's loader, the Khronos glTF-Validator), pinned.
# Tests that need them skip without; a machine without the npm registry still builds atu.
gltf_check_dir="$data_dir/node/gltf-check-1"
if [ ! -f "$gltf_check_dir/.complete" ]; then
  echo "setup.sh: fetching three@0.160.0 and gltf-validator@2.0.0-dev.3.10 (glTF checks) into $gltf_check_dir"
  if npm install --prefix "$gltf_check_dir" --no-save --no-audit --no-fund --ignore-scripts --loglevel=error \
      three@0.160.0 gltf-validator@2.0.0-dev.3.10 >/dev/null; then
    touch "$gltf_check_dir/.complete"
  else
    echo "setup.sh: warning: could not fetch the glTF checkers; their tests will skip" >&2
  fi
fi

if [ "$build" -eq 1 ]; then
  cmake --preset release >/dev/null
  cmake --build --preset release
  echo "setup.sh: built build/release/atu"
  # The open pose prior for the default body, trained once (about 2 minutes) on Debian's CMU
  # clips less the tracking benchmark's windows (so the benchmark scores motion the prior has
  # not seen); the commands that fit a body use it unless given --prior. One thread, because
  # the sums of a threaded training differ with the core count, and so would every machine's
  # prior and benchmark numbers (two threads gave a held-out 90th percentile of 16.31 degrees
  # against one thread's 15.75). A prior whose record does not say one thread (an older setup
  # trained with every core and did not record it) is trained again.
  prior="$data_dir/models/pose-prior-default-v2.npz"
  if [ ! -f "$prior" ] || ! grep -Eq '"threads": 1,?$' "$prior.json" 2>/dev/null; then
    if [ -f "$prior" ]; then echo "setup.sh: $prior does not record a one-thread training; training it again"; fi
    echo "setup.sh: training the pose prior for the default body into $prior"
    mkdir -p "$(dirname "$prior")"
    # The summary is moved in after the prior, so a summary saying one thread never sits beside
    # an older prior.
    if build/release/atu --threads 1 prior train --model default --hold-out benchmark -o "$prior.partial.npz" \
      --json "$prior.partial.json"; then
      mv "$prior.partial.npz" "$prior"
      mv "$prior.partial.json" "$prior.json"
    else
      echo "setup.sh: warning: training the pose prior failed; atu runs with the one before, if any, else without" \
        "unless given --prior" >&2
    fi
  fi
fi

#!/usr/bin/env bash
# Installs every Debian package nlinkrl needs (idempotent: only what is missing).
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build
  libtorch-dev libeigen3-dev libfmt-dev catch2 libcli11-dev libtomlplusplus-dev
  nlohmann-json3-dev libbenchmark-dev
  zlib1g-dev                             # the native policy-file reader (TorchScript's compressed records)
  libopenblas0-pthread libopenblas-dev  # without it LibTorch uses the ~3x slower reference BLAS
  libmujoco-dev                          # independent reference: tests and `nlinkrl bench env`
  python3 python3-torch python3-numpy python3-matplotlib
  python3-onnx                           # `nlinkrl export --format onnx`: onnx.checker, and its test
  python3-pil                            # `nlinkrl animate`: GIFs (matplotlib draws, Pillow writes)
  ffmpeg                                 # `nlinkrl animate`: MP4s (libx264), and ffprobe for its test
  python3-dev pybind11-dev               # the `nlinkrl` Python module (build/python)
  python3-pip python3-setuptools python3-venv  # `pip install .` of the module (tests/python/test_pip.py)
  python3-cloudpickle python3-typing-extensions  # Gymnasium (tests: ../shared/thirdparty or a user install)
  python3-pandas                         # Stable-Baselines3 (tests: ../shared/thirdparty or a user install)
  python3-optuna                         # tools/tune.py: Optuna studies over `nlinkrl train`
  slurm-wlm munge                        # the real single-node Slurm test of sweeps (tools/slurm)
  clang libclang-rt-14-dev               # tools/fuzz.sh: clang++ and libclang_rt.fuzzer/asan/ubsan
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "setup: missing packages: ${missing[*]}" >&2
  echo "setup: run as root (or: sudo $0) to install them with apt-get" >&2
  exit 1
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"

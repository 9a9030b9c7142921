#!/usr/bin/env bash
# Install the Debian packages softreach needs, if any is missing. Safe to run repeatedly.
#   coinor-libipopt-dev  Ipopt 3.11 + MUMPS (linked through ipopt-sys)
#   libmetis-dev         METIS 5: nested-dissection ordering of the tangent (-lmetis)
#   cmake, libclang-dev  ipopt-sys builds a small C++ shim and runs bindgen
#   pkg-config           build.rs asks it for Ipopt's version
#   g++                  the shim is C++
#   fonts-dejavu-core    the font for plot labels
#   chromium             headless browser: tests/inputs/viewer.rs opens boundary.html and checks a
#                        screenshot of its 3D view
#   libopenblas0-serial  a fast serial BLAS for MUMPS (3.5-6x faster than reference BLAS);
#                        installing it switches the libblas.so.3 alternative, no rebuild needed
#   python3, python3-venv, python3-pip
#                        the Python package (`pip install ./python`, `make python`): an
#                        interpreter (>= 3.9), venv and pip; its build tools (maturin) and
#                        dependencies (numpy; pytest and matplotlib for tests and the example)
#                        come from PyPI through pip
set -euo pipefail
pkgs=(coinor-libipopt-dev libmetis-dev cmake libclang-dev pkg-config g++ libopenblas0-serial fonts-dejavu-core chromium
  python3 python3-venv python3-pip)
missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "installing Debian packages: ${missing[*]}" >&2
if [ "$(id -u)" -eq 0 ]; then
  SUDO=""
elif command -v sudo >/dev/null 2>&1; then
  SUDO="sudo"
else
  echo "error: need root (or sudo) to install: ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

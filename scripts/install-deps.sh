#!/usr/bin/env bash
# Installs the Debian 12 packages naograsp builds and tests with. Idempotent: installs only what is missing.
# Usage: scripts/install-deps.sh [--optional]   (--optional also installs the peer libraries: OMPL, urdfdom, KDL, MuJoCo)
set -euo pipefail

required=(build-essential cmake ninja-build pkg-config lld clang libclang-rt-14-dev
  libpcl-dev libeigen3-dev libopencv-dev liboctomap-dev libdynamicedt3d-dev libfcl-dev libceres-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libgtest-dev libbenchmark-dev zlib1g-dev)
# Peers, reference checks and the MuJoCo rehearsal: the project builds without them, tests and benchmarks use
# them where present.
optional=(libompl-dev liburdfdom-dev liborocos-kdl-dev libmujoco-dev)

want=("${required[@]}")
if [[ "${1:-}" == "--optional" || "${NAOGRASP_OPTIONAL_DEPS:-1}" == "1" ]]; then
  want+=("${optional[@]}")
fi

missing=()
for p in "${want[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#want[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

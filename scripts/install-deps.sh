#!/usr/bin/env bash
# Installs every Debian 12 package posewatch needs to build, test and run the demo.
# Idempotent and non-interactive; run as root (or with sudo available).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config clang-format clang-14 libclang-rt-14-dev
  libflann-dev liblz4-dev libceres-dev libeigen3-dev libglm-dev
  libglfw3-dev libgl-dev libgl1-mesa-dri libhidapi-dev
  libasio-dev libssl-dev libprotobuf-dev protobuf-compiler
  libcli11-dev libspdlog-dev libfmt-dev libtomlplusplus-dev nlohmann-json3-dev
  libsqlite3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libxxhash-dev zlib1g-dev libstb-dev libepoxy-dev libsodium-dev liblo-dev libnats-dev nats-server
  openssl xvfb xauth
  systemd dpkg-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"

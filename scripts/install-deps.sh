#!/usr/bin/env bash
# Installs what a fresh Debian machine needs to build and test the project:
# clang/libclang for the bindgen of iceoryx2 and opencv, OpenCV 4.6 itself, fontconfig and a TrueType font for the PNG
# figures, pkg-config, systemd (its systemd-analyze scores the units), git (the fresh-clone test), iproute2 (the two-host test's network namespaces), openssl (the TLS test's certificates), python3-venv (the ROS 2 tests' peer:
# Eclipse Cyclone DDS, rosbags and mcap-ros2-support, in a venv under target/). Idempotent: does nothing when everything is present.
set -euo pipefail
packages=(clang libclang-dev libopencv-dev libfontconfig1-dev fonts-dejavu-core pkg-config systemd git iproute2 openssl python3-venv)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}" >&2
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
command -v cargo >/dev/null || { echo "install-deps: cargo not found; install a Rust toolchain (rustup) first" >&2; exit 1; }
# The ROS 2 tests' peer, which this project did not write: Eclipse Cyclone DDS (ROS 2's rmw_cyclonedds middleware,
# the C library in the wheel), and the two readers of ROS 2 MCAP. The tests find it at target/cyclonedds-venv.
venv="$(dirname "$0")/../target/cyclonedds-venv"
python_packages=(cyclonedds==11.0.1 rosbags==0.11.9 mcap-ros2-support==0.6.0)
if ! "$venv/bin/python" -c "import cyclonedds, rosbags, mcap_ros2" >/dev/null 2>&1; then
  echo "install-deps: installing ${python_packages[*]} into $venv" >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check "${python_packages[@]}"
fi

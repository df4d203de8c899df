#!/usr/bin/env bash
# furprt's set-up on Debian 12, as root. Idempotent: it installs only what is missing and
# does nothing on a machine that already has everything.
#
#   bash tools/setup.sh         # build, test and run furprt
#   bash tools/setup.sh --dev   # also edit its shaders (`cargo run --release -p furprt-shaders`)
#
# System packages:
# * gcc and libc6-dev: Rust's linker on Linux. No crate furprt builds compiles C or C++: its
#   SPIR-V is committed (shaders/spv, docs/shaders.md);
# * the Vulkan loader, Mesa's lavapipe (a CPU Vulkan 1.3 device) and the Khronos validation
#   layers, which every GPU test runs under;
# * Xvfb and xauth: the viewer's tests run `furprt view` on a virtual X server (and
#   `xvfb-run` needs xauth);
# * the libraries the viewer's window code opens with dlopen at run time, which no package
#   above pulls in: libX11, libXcursor, libX11-xcb and libXi (x11-dl, for winit), libxcb
#   (x11rb's dl-libxcb), libxkbcommon and libxkbcommon-x11 (xkbcommon-dl). The Vulkan loader
#   dlopens lavapipe and the validation layer, both listed above. The viewer names a missing
#   one (src/bin/furprt/view/libs.rs); tests/runtime_libs.rs fails when a library the binary
#   maps at run time comes from a package this list does not bring in;
# * curl and certificates for rustup.
# With --dev, the shader generator's: g++, cmake, ninja, git and python3, with which the
# shaderc crate builds the shader compiler from source (Debian 12's libshaderc is underlinked
# and cannot be linked).
set -euo pipefail

packages=(ca-certificates curl gcc libc6-dev
  libvulkan1 mesa-vulkan-drivers vulkan-validationlayers xvfb xauth
  libx11-6 libxcursor1 libx11-xcb1 libxi6 libxcb1 libxkbcommon0 libxkbcommon-x11-0)
case "${1:-}" in
  "") ;;
  --dev) packages+=(g++ make cmake ninja-build git python3) ;;
  *) echo "setup: unknown argument '$1' (none, or --dev)" >&2; exit 1 ;;
esac

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: run as root to install system packages" >&2
    exit 1
  fi
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# Rust: Debian 12's cargo is too old for the crates furprt uses, so use rustup. Installed
# under /usr/local with links in /usr/local/bin, so the next command in the same shell
# finds cargo without sourcing anything.
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: installing the Rust toolchain with rustup" >&2
  export RUSTUP_HOME=/usr/local/rustup CARGO_HOME=/usr/local/cargo
  curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs |
    sh -s -- -y --profile minimal --default-toolchain stable --no-modify-path
  for tool in cargo rustc rustup; do
    ln -sf "$CARGO_HOME/bin/$tool" /usr/local/bin/$tool
  done
fi

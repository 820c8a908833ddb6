#!/usr/bin/env bash
# One idempotent set-up step: system packages (Vulkan/Mesa >= 24.3, libusb, Sweet Home 3D
# furniture), a virtual environment at .venv, the package in editable mode with its dev and ray extras,
# and a render self-check. Safe to run again: each step is skipped when already satisfied.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
STAMP=.venv/.mopor-setup-stamp
HASH=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)

log() { printf '[setup] %s\n' "$*"; }

need_apt=0
for pkg in mesa-vulkan-drivers libvulkan1 libusb-1.0-0 sweethome3d-furniture ffmpeg; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need_apt=1
done
mesa_ok() {
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || echo 0)
  dpkg --compare-versions "$v" ge 24.3
}
mesa_ok || need_apt=1

if [ "$need_apt" = 1 ]; then
  if [ "$(id -u)" != 0 ]; then
    echo "[setup] system packages missing and not root: install mesa-vulkan-drivers (>= 24.3), libvulkan1, libusb-1.0-0, sweethome3d-furniture" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
  if [ "$codename" = bookworm ] && [ ! -f /etc/apt/sources.list.d/bookworm-backports.sources ]; then
    log "adding bookworm-backports (Mesa >= 24.3 for lavapipe)"
    cat > /etc/apt/sources.list.d/bookworm-backports.sources <<SRC
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm-backports
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
  fi
  APTLOG=$(mktemp /tmp/mopor-apt.XXXXXX.log)
  aptq() { "$@" >>"$APTLOG" 2>&1 || { echo "[setup] failed: $* (log: $APTLOG)" >&2; tail -20 "$APTLOG" >&2; exit 1; }; }
  log "apt-get update; installing Vulkan/Mesa, libusb, Sweet Home 3D furniture, ffmpeg (log: $APTLOG)"
  aptq apt-get update
  if [ "$codename" = bookworm ]; then
    aptq apt-get install -y -t bookworm-backports mesa-vulkan-drivers libvulkan1
  else
    aptq apt-get install -y mesa-vulkan-drivers libvulkan1
  fi
  aptq apt-get install -y libusb-1.0-0 sweethome3d-furniture ffmpeg
fi
mesa_ok || { echo "[setup] mesa-vulkan-drivers is older than 24.3: SAPIEN needs VK_KHR_external_semaphore_fd from lavapipe >= 24.3" >&2; exit 1; }

if [ ! -x .venv/bin/python ]; then
  log "creating .venv"
  python3 -m venv .venv
fi
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$HASH" ]; then
  log "installing python packages into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  # torch first and pinned: the local CPU wheel; unpinned torch pulls a multi-GB CUDA build.
  .venv/bin/python -m pip install -q torch==2.13.0
  .venv/bin/python -m pip install -q -e ".[dev,ray]"
  echo "$HASH" > "$STAMP"
fi
KJSON=.venv/share/jupyter/kernels/python3/kernel.json
if ! grep -q "$ROOT/.venv/bin/python" "$KJSON" 2>/dev/null; then
  log "registering .venv/bin/python as the notebooks' 'python3' Jupyter kernel"
  .venv/bin/python -m ipykernel install --sys-prefix >/dev/null
fi
log "render self-check"
.venv/bin/python -m mopor_maniskill.selfcheck
log "ok"

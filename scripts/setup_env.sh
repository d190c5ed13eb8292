# Shared set-up steps for scripts/test.sh and scripts/studio.sh (sourced, not run).

# Debian packages: Xvfb and the libraries Qt's xcb platform plugin loads, plus Mesa for GL.
SYSTEM_PACKAGES=(xvfb xauth libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-image0
  libxcb-render-util0 libxcb-xinerama0 libxcb-xkb1 libxkbcommon-x11-0 libxcb-shape0
  libxcb-randr0 libegl1 libgl1 libgl1-mesa-dri libegl-mesa0 libfontconfig1 libdbus-1-3
  libsndfile1 libpulse0 libasound2 libva-drm2  # libva-drm2: QtMultimedia's FFmpeg backend
  fonts-noto-color-emoji  # emoji in prompts are drawn, not shown as boxes
  libxtst6  # the tests' real clicks and keys through the X server (tests/ui/x_input.py)
  blender python3-numpy)  # a real client: the tests import exported files with Blender's own importers

ensure_system_packages() {
  local missing=()
  for pkg in "${SYSTEM_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "Installing Debian packages: ${missing[*]}"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

# The virtual environment takes about 7.5 GB (torch's build with its CUDA libraries, Qt):
# say so before pip fails half-way with "No space left on device".
VENV_FREE_MB=9000

ensure_disk_space() {
  local free_mb
  free_mb=$(df -Pm . | awk 'NR == 2 {print $4}')
  if [ -n "$free_mb" ] && [ "$free_mb" -lt "$VENV_FREE_MB" ]; then
    echo "error: the virtual environment needs about ${VENV_FREE_MB} MB free here ($(pwd)); only ${free_mb} MB are." >&2
    echo "Free some space (old clones and their .venv folders, pip caches) and run this again." >&2
    return 1
  fi
}

ensure_venv() {
  # A set-up stopped half-way can leave a .venv without pip: make it again.
  if [ ! -x .venv/bin/python ] || ! .venv/bin/python -m pip --version >/dev/null 2>&1; then
    rm -rf .venv
    python3 -m venv .venv
  fi
  # torch and torchvision are pinned in pyproject.toml to the builds this machine carries.
  if ! .venv/bin/python -c "import amd_core, torch, PySide6, moderngl, pytestqt" 2>/dev/null \
     || [ pyproject.toml -nt .venv/.installed ]; then
    ensure_disk_space
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -e '.[test]'
    touch .venv/.installed
  fi
}

#!/usr/bin/env bash
# CuraEngine and Ultimaker's printer definitions for the real-slicer test (tests/test_slicer.py).
#
# Debian 12: the engine is the `cura-engine` package; the definitions ship only in the `cura` GUI
# package (~500 MB with its dependencies), so we download that .deb alone and unpack just the
# JSON files the Ultimaker 2+ needs into $DEST (default /opt/moldgen-cura):
#   $DEST/definitions/{fdmprinter,fdmextruder,ultimaker,ultimaker2,ultimaker2_plus}.def.json
#   $DEST/extruders/{ultimaker2,ultimaker2_plus}_extruder_0.def.json
# ultimaker2_plus inherits ultimaker2 -> ultimaker -> fdmprinter, and CuraEngine resolves the whole
# chain (without ultimaker2/ultimaker it fails "Inherited JSON file not found"), and the parent's
# extruder train too. moldgen.files.slicer looks there (or in $MOLDGEN_CURA_DEFINITIONS). Idempotent:
# when the engine and the files are present it does nothing. Needs root (apt); says why when not.
set -euo pipefail

DEST="${MOLDGEN_CURA_HOME:-/opt/moldgen-cura}"
DEFS=(definitions/fdmprinter.def.json definitions/fdmextruder.def.json
      definitions/ultimaker.def.json definitions/ultimaker2.def.json
      definitions/ultimaker2_plus.def.json
      extruders/ultimaker2_extruder_0.def.json extruders/ultimaker2_plus_extruder_0.def.json)

have_all() {
  command -v CuraEngine >/dev/null 2>&1 || return 1
  local f
  for f in "${DEFS[@]}"; do [ -s "$DEST/$f" ] || return 1; done
}

if have_all; then
  echo "cura: CuraEngine ($(command -v CuraEngine)) and definitions in $DEST already installed"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "cura: not root, cannot apt-get install cura-engine" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive

updated=0
apt_update() {
  if [ "$updated" -eq 0 ]; then
    echo "cura: apt-get update"
    apt-get update -qq
    updated=1
  fi
}
# Update the package lists only when they do not know the packages (or an install/download fails
# on stale lists below).
if ! apt-cache show cura-engine >/dev/null 2>&1 || ! apt-cache show cura >/dev/null 2>&1; then
  apt_update
fi

if ! command -v CuraEngine >/dev/null 2>&1; then
  echo "cura: apt-get install cura-engine"
  apt-get install -y -qq --no-install-recommends cura-engine >/dev/null \
    || { apt_update; apt-get install -y -qq --no-install-recommends cura-engine >/dev/null; }
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# apt-get download drops privileges to _apt, which must be able to write here.
if id _apt >/dev/null 2>&1; then chown _apt "$tmp"; fi
echo "cura: apt-get download cura (definitions only)"
(cd "$tmp" && { apt-get download -qq cura || { apt_update; apt-get download -qq cura; }; })
deb="$(ls "$tmp"/cura_*.deb)"
dpkg-deb -x "$deb" "$tmp/x"
src="$tmp/x/usr/share/cura/resources"
mkdir -p "$DEST/definitions" "$DEST/extruders"
for f in "${DEFS[@]}"; do
  [ -s "$src/$f" ] || { echo "cura: $f not in $deb" >&2; exit 1; }
  install -m 644 "$src/$f" "$DEST/$f"
done
dpkg-deb -f "$deb" Version > "$DEST/VERSION"

have_all
echo "cura: CuraEngine $(command -v CuraEngine); definitions $(cat "$DEST/VERSION") in $DEST"

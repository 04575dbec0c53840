#!/usr/bin/env bash
# Re-fetch the three.js that `moldgen serve`'s page uses, into package data (no CDN at run time):
# npm installs three (pinned below) and esbuild into a temporary directory; esbuild bundles
# three's ES module with the two addons the page uses (STLLoader, OrbitControls) into one
# minified ES module. three no longer ships a minified module build (its build/ has
# three.module.js + three.core.js only), hence the bundle. The LICENSE is copied beside it.
#   bash .ci/vendor_three.sh            # the pinned version
#   THREE_VERSION=0.188.0 bash .ci/vendor_three.sh
set -euo pipefail
THREE_VERSION="${THREE_VERSION:-0.187.0}"
ESBUILD_VERSION="${ESBUILD_VERSION:-0.28.2}"
root="$(cd "$(dirname "$0")/.." && pwd)"
dest="$root/moldgen/serve/static/vendor/three"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
npm init -y >/dev/null
npm install --no-audit --no-fund --silent "three@$THREE_VERSION" "esbuild@$ESBUILD_VERSION"
cat > entry.js <<'JS'
export * from 'three';
export { STLLoader } from 'three/examples/jsm/loaders/STLLoader.js';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
JS
./node_modules/.bin/esbuild entry.js --bundle --format=esm --minify --legal-comments=eof \
  --log-level=warning --outfile=three.min.js
mkdir -p "$dest"
cp three.min.js "$dest/three.min.js"
cp node_modules/three/LICENSE "$dest/LICENSE"
printf 'three %s (npm), bundled with STLLoader and OrbitControls by esbuild %s\n' \
  "$THREE_VERSION" "$ESBUILD_VERSION" > "$dest/VERSION"
echo "vendored three $THREE_VERSION into $dest ($(wc -c < "$dest/three.min.js") bytes)"

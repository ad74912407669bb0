#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Decodes a mesh folder with neuroglancer's own Draco decoder (tools/neuroglancer_check.mjs): the
# neuroglancer npm package is fetched once into a cache folder (needs Node.js, npm and the npm
# registry; not part of the tests, which must run without them).
# Usage: tools/neuroglancer_check.sh MESH_FOLDER [CACHE]   (CACHE: default ~/.cache/brickcast-neuroglancer)
set -euo pipefail
FOLDER="$1"; CACHE="${2:-$HOME/.cache/brickcast-neuroglancer}"; VERSION=2.41.2
WASM="$CACHE/package/lib/mesh/draco/neuroglancer_draco.wasm"
if [ ! -f "$WASM" ]; then
    mkdir -p "$CACHE"
    (cd "$CACHE" && npm pack "neuroglancer@$VERSION" > /dev/null && tar xzf "neuroglancer-$VERSION.tgz")
fi
node "$(dirname "$0")/neuroglancer_check.mjs" "$WASM" "$FOLDER"

#!/usr/bin/env bash
# Copies the three.js files the viewer embeds from the npm package (package.json pins the
# version) into scene/vendor/three/, with the package's licence. Run after changing the pin:
#   cd scene/js && npm ci && ./vendor.sh
set -euo pipefail
cd "$(dirname "$0")"
three=node_modules/three
out=../vendor/three
mkdir -p "$out"
cp "$three/build/three.core.js" "$three/build/three.module.js" "$out/"
cp "$three/examples/jsm/controls/OrbitControls.js" "$out/"
cp "$three/LICENSE" "$out/LICENSE"
version=$(node -p "require('./$three/package.json').version")
cat > "$out/NOTICE.md" <<NOTICE
# three.js $version

From the npm registry (package \`three\`, version $version, pinned in \`scene/js/package.json\`),
copied unmodified by \`scene/js/vendor.sh\`: \`build/three.core.js\`, \`build/three.module.js\`,
\`examples/jsm/controls/OrbitControls.js\`. MIT License, © three.js authors: see \`LICENSE\` here.
\`tipiano view\` embeds them in every page it writes (as data: modules of an import map), so the
page needs no network.
NOTICE
echo "vendored three.js $version into $out"

#!/usr/bin/env bash
# Re-blesses the golden images: renders them and overwrites tests/golden/*.png. Never run by
# the tests themselves; review the new images before committing them.
set -euo pipefail
cd "$(dirname "$0")/.."
FURPRT_BLESS=1 cargo test --release --test render --test mesh_render golden -- --nocapture

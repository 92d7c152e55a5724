#!/usr/bin/env bash
# Browser test of the HTML report (issue 11): a real Chromium (Debian's package, installed if
# missing) renders the quick study's page headless at a desktop and a phone width. Checks:
# the screenshots are not blank (distinct colours, non-white share; tests/browser/check_png.py),
# the rendered DOM (--dump-dom) holds every figure id, the page references no external URL,
# and each render finishes within RENDER_LIMIT_S seconds.
# Run from the repository root after `cargo build --release` (CI: .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
RENDER_LIMIT_S=${RENDER_LIMIT_S:-60}
# The screenshots and page go to BROWSER_OUT when it is set (kept); otherwise to a temporary
# directory that is removed at the end.
if [ -n "${BROWSER_OUT:-}" ]; then
    OUT=$BROWSER_OUT
else
    OUT=$(mktemp -d)
    trap 'rm -rf "$OUT"' EXIT
fi
mkdir -p "$OUT"

if ! command -v chromium >/dev/null 2>&1; then
    echo "browser.sh: installing Debian's chromium"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
chromium --version

cargo build --release --quiet
FLEXSA=target/release/flexsa
$FLEXSA run studies/quick.json -o "$OUT/quick.report.json" --store "$OUT/quick.flexsa.sqlite" -q
PAGE="$OUT/quick.report.html"
test -s "$PAGE"
echo "browser.sh: $PAGE, $(wc -c <"$PAGE") bytes"

# No external URL: no http(s) or protocol-relative reference in src/href/url(); SVG's xmlns
# declarations are not references.
if grep -oE '(src|href)="[^"]*"|url\([^)]*\)' "$PAGE" | grep -Eq 'https?:|//'; then
    echo "browser.sh: FAIL: the page references an external URL:"
    grep -oE '(src|href)="[^"]*"|url\([^)]*\)' "$PAGE" | grep -E 'https?:|//'
    exit 1
fi
if grep -qiE '<script|<link |@import' "$PAGE"; then
    echo "browser.sh: FAIL: the page has a script, a link element or an @import"
    exit 1
fi

FLAGS=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
    --disable-background-networking --disable-component-update --disable-sync
    --hide-scrollbars --disable-extensions)
render() { # name width height, extra args...
    local name=$1 width=$2 height=$3
    shift 3
    local profile
    profile=$(mktemp -d)
    local start end
    start=$(date +%s%N)
    timeout "$RENDER_LIMIT_S" chromium "${FLAGS[@]}" --user-data-dir="$profile" \
        --window-size="$width,$height" "$@" "file://$(realpath "$PAGE")" 2>"$OUT/$name.stderr"
    end=$(date +%s%N)
    rm -rf "$profile"
    echo "browser.sh: $name rendered in $(((end - start) / 1000000)) ms (limit $RENDER_LIMIT_S s)" >&2
}

render dom 1366 900 --dump-dom >"$OUT/quick.dom.html"
for id in fig-1 fig-2 fig-3 fig-4 fig-5 fig-6 fig-7 fig-8 findings warnings; do
    if ! grep -q "id=\"$id\"" "$OUT/quick.dom.html"; then
        echo "browser.sh: FAIL: the rendered DOM has no element with id $id"
        exit 1
    fi
done
SVGS=$(grep -o '<svg' "$OUT/quick.dom.html" | wc -l)
echo "browser.sh: the DOM holds every figure id and $SVGS inline SVGs"
test "$SVGS" -ge 12

render desktop 1366 3000 --screenshot="$OUT/desktop.png"
render phone 390 3000 --screenshot="$OUT/phone.png" --force-device-scale-factor=1
python3 tests/browser/check_png.py "$OUT/desktop.png" 50 0.05
python3 tests/browser/check_png.py "$OUT/phone.png" 50 0.05
echo "browser.sh: OK (screenshots in $OUT${BROWSER_OUT:+, kept}; set BROWSER_OUT=DIR to keep them)"

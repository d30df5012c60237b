#!/usr/bin/env bash
# A real window under Xvfb: launch the release binary on a rig, take a screenshot of the screen
# and check it shows the skeleton's colours; drag a goal handle with xdotool and check, through
# the app's state dump, that the goal moved and its effector followed. Prints the time to the
# first frame and the per-frame CPU time the app logs. The rig must have a goal on EFFECTOR
# (default wrist_l: the humanoid file read as any file, goals by role); COLOURS (comma-separated names from the list below) must be on screen.
#   .ci/xvfb-smoke.sh [BINARY] [RIG] [EFFECTOR] [COLOURS]
set -euo pipefail
bin=${1:-target/release/ik-playground}
rig=${2:-assets/humanoid.gltf}
effector=${3:-wrist_l}
colours=${4:-pin amber,ball cyan,bone ivory}
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
export XDG_RUNTIME_DIR="$work/xdg"
mkdir -m 700 "$XDG_RUNTIME_DIR"
display=:$((90 + RANDOM % 9))
Xvfb "$display" -screen 0 1600x900x24 -nolisten tcp >"$work/xvfb.log" 2>&1 &
export DISPLAY=$display
for _ in $(seq 50); do xdpyinfo >/dev/null 2>&1 && break; sleep 0.1; done

RUST_LOG=${RUST_LOG:-ik_playground=info} "$bin" "$rig" --dump-state "$work/state.json" >"$work/app.log" 2>&1 &
app=$!
for _ in $(seq 100); do [ -s "$work/state.json" ] && break; sleep 0.1; done
[ -s "$work/state.json" ] || { echo "the app wrote no state dump"; cat "$work/app.log"; exit 1; }
sleep 2

import -window root "$work/shot.png"
python3 - "$work/shot.png" "$colours" <<'PY'
import subprocess, sys
# decode with ImageMagick into raw RGB
w, h = (int(v) for v in subprocess.check_output(["identify", "-format", "%w %h", sys.argv[1]]).split())
rgb = subprocess.check_output(["convert", sys.argv[1], "-depth", "8", "rgb:-"])
px = [rgb[i:i + 3] for i in range(0, len(rgb), 3)]
distinct = len(set(px[::7]))
def near(c, ref, tol=40):
    return all(abs(a - b) <= tol for a, b in zip(c, ref))
palette = {"pin amber": (0xff, 0xa0, 0x28), "ball cyan": (0x30, 0xc4, 0xe8), "bone ivory": (0xc9, 0xc3, 0xb5)}
colours = {name: palette[name] for name in sys.argv[2].split(",")}
found = {name: sum(1 for c in px[::3] if near(c, ref)) for name, ref in colours.items()}
print("screenshot %dx%d: %d distinct colours; skeleton pixels %s" % (w, h, distinct, found))
if distinct < 50:
    sys.exit("the screen looks blank")
missing = [n for n, k in found.items() if k < 20]
if missing:
    sys.exit("skeleton colours missing: %s" % missing)
PY

read -r x y before < <(python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
g = next(g for g in d["goals"] if g["effector"] == sys.argv[2])
print(int(g["screen"][0]), int(g["screen"][1]), json.dumps(g["effector_position"]))' "$work/state.json" "$effector")
xdotool mousemove "$x" "$y"; sleep 0.3
xdotool mousedown 1
for _ in $(seq 12); do xdotool mousemove_relative -- -4 -2; sleep 0.05; done
# keep dragging in small circles (enough frames for the app's per-frame CPU log), then let go
python3 -c '
import math
pts = [(round(20 * math.cos(2 * math.pi * k / 40)), round(20 * math.sin(2 * math.pi * k / 40))) for k in range(321)]
prev = (20, 0)
print("mousemove_relative -- -20 0")
for p in pts[1:]:
    print("mousemove_relative -- %d %d" % (p[0] - prev[0], p[1] - prev[1]))
    print("sleep 0.025")
    prev = p
print("mousemove_relative -- -20 0")' > "$work/circle.xdo"
xdotool mousemove_relative -- 20 0
xdotool "$work/circle.xdo"
xdotool mouseup 1
sleep 2
python3 - "$work/state.json" "$before" "$effector" <<'PY' || { grep "moved to" "$work/app.log" | head -3; grep "moved to" "$work/app.log" | tail -2; exit 1; }
import json, math, sys
d = json.load(open(sys.argv[1]))
before = json.loads(sys.argv[2])
g = next(g for g in d["goals"] if g["effector"] == sys.argv[3])
moved = math.dist(g["effector_position"], before)
print("after the drag: goal %s, effector %s (moved %.1f mm), residual %.3f mm" % (
    [round(v, 4) for v in g["goal"]], [round(v, 4) for v in g["effector_position"]], 1e3 * moved, 1e3 * g["error"]))
if moved < 0.01:
    sys.exit("dragging the goal did not move the effector")
if g["error"] > 1e-3:
    print("FAIL: the effector did not reach the dragged goal"); sys.exit(1)
PY
grep -E "first frame|frame CPU" "$work/app.log" | sed 's/^\[[^]]*\] //' || true
grep -q "moved to" "$work/app.log" || { echo "no goal-move log line"; exit 1; }
cp "$work/app.log" /tmp/last-app.log 2>/dev/null || true
kill "$app"
echo "xvfb smoke test: ok"

#!/usr/bin/env bash
# A real window under Xvfb, posed as a user does: on the built-in humanoid, click the left hand's
# goal, press P for a pole and let the chase settle; then drag the pole's sphere 200 px down
# with xdotool and check, through the app's state dump, that the elbow swung toward it while the
# hand stayed on its goal; the arm is straight (at full reach the elbow cannot move without the
# hand), so the hand is then nudged toward the body and the elbow must swing toward the pole.
#   .ci/xvfb-pole.sh [BINARY]
set -euo pipefail
bin=${1:-target/release/ik-playground}
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
export XDG_RUNTIME_DIR="$work/xdg"
mkdir -m 700 "$XDG_RUNTIME_DIR"
display=:$((80 + RANDOM % 9))
Xvfb "$display" -screen 0 1600x900x24 -nolisten tcp >"$work/xvfb.log" 2>&1 &
export DISPLAY=$display
for _ in $(seq 50); do xdpyinfo >/dev/null 2>&1 && break; sleep 0.1; done

RUST_LOG=${RUST_LOG:-ik_playground=info} "$bin" --dump-state "$work/state.json" >"$work/app.log" 2>&1 &
for _ in $(seq 100); do [ -s "$work/state.json" ] && break; sleep 0.1; done
[ -s "$work/state.json" ] || { echo "the app wrote no state dump"; cat "$work/app.log"; exit 1; }
sleep 2

# FIELD of the goal on EFFECTOR (a pole when POLE is 1) in the dump, as JSON
field() {
    python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
g = next(g for g in d["goals"] if g["effector"] == sys.argv[2] and g["pole"] == (sys.argv[3] == "1"))
print(json.dumps(g[sys.argv[4]]) if sys.argv[4] != "screen" else "%d %d" % tuple(g["screen"]))' \
        "$work/state.json" "$1" "$2" "$3"
}
drag() { # from x y, by dx dy in 20 steps
    xdotool mousemove "$1" "$2"; sleep 0.3
    xdotool mousedown 1
    for _ in $(seq 20); do xdotool mousemove_relative -- "$(($3 / 20))" "$(($4 / 20))"; sleep 0.05; done
    sleep 0.3
    xdotool mouseup 1
}

read -r hx hy < <(field hand_l 0 screen)
xdotool mousemove "$hx" "$hy" click 1; sleep 0.5
# no window manager: give the window under the pointer the keyboard focus first
eval "$(xdotool getmouselocation --shell)"
xdotool windowfocus --sync "$WINDOW" 2>/dev/null || true
xdotool key --window "$WINDOW" p; sleep 3
field elbow_l 1 effector >/dev/null || { echo "FAIL: P added no pole on elbow_l"; exit 1; }
elbow_before=$(field elbow_l 1 effector_position)
hand_goal=$(field hand_l 0 goal)
pole_before=$(field elbow_l 1 goal)
read -r px py < <(field elbow_l 1 screen)
drag "$px" "$py" 0 200
sleep 3
python3 - "$work/state.json" "$pole_before" "$hand_goal" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
before, hand_goal = json.loads(sys.argv[2]), json.loads(sys.argv[3])
pole = next(g for g in d["goals"] if g["pole"])
hand = next(g for g in d["goals"] if g["effector"] == "hand_l" and not g["pole"])
print("pole dragged %.0f mm; hand %.2f mm from its goal; converged %s" % (
    1e3 * math.dist(pole["goal"], before), 1e3 * hand["error"], d["converged"]))
if math.dist(pole["goal"], before) < 0.05:
    sys.exit("FAIL: the pole's sphere did not move")
if hand["error"] > 1e-3 or math.dist(hand["goal"], hand_goal) > 1e-9:
    sys.exit("FAIL: the hand left its goal")
PY
# the arm is straight: nudge the hand toward the body, so that the elbow can bend
elbow_before=$(field elbow_l 1 effector_position)
read -r hx hy < <(field hand_l 0 screen)
read -r sx sy < <(field elbow_l 1 screen)
drag "$hx" "$hy" "$(( (sx - hx) / 4 ))" 0
sleep 3
python3 - "$work/state.json" "$elbow_before" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
before = json.loads(sys.argv[2])
pole = next(g for g in d["goals"] if g["pole"])
hand = next(g for g in d["goals"] if g["effector"] == "hand_l" and not g["pole"])
elbow = pole["effector_position"]
toward = math.dist(before, pole["goal"]) - math.dist(elbow, pole["goal"])
print("hand nudged: the elbow came %.1f mm closer to the pole; hand %.2f mm from its goal; converged %s" % (
    1e3 * toward, 1e3 * hand["error"], d["converged"]))
if toward < 0.03:
    sys.exit("FAIL: the elbow did not swing toward the pole")
if hand["error"] > 1e-3:
    sys.exit("FAIL: the hand did not follow its goal")
PY
echo "xvfb pole check: ok"

#!/usr/bin/env bash
# Makes the calibration inputs in calib/ and calib/calib.yaml, deterministically (fixed seeds):
#
# 1. calib/captures/: a simulated MARKER CAPTURE SET for the canonical camera pose of clouds/README.md.
#    15 joint samples of the right arm (4 DOF) spread over its workspace in front of the torso; for each,
#    `naograsp fk` gives T_torso_hand and the green marker sphere (radius 2 cm) is placed at
#    T_torso_hand * (0.03, 0, 0) m (its centre 3 cm ahead of the hand point, along the hand's x).
#    Each sample becomes a scene (capture_NN.yaml) that `naograsp simulate` renders with the Kinect v1 noise
#    model (seed = 100 + NN) into capture_NN.pcd (organized 640x480, binary_compressed). The scene holds only
#    the marker: the table the scene format requires stands behind the Kinect, out of view, so each PCD is a
#    few kB instead of ~600 kB for a full table. The last sample raises the arm so that the marker is above the
#    camera's field of view: the calibration must skip and report it. joints.csv is the joint log (degrees).
# 2. calib/pairs_canonical.csv: SYNTHETIC common points for the same camera (the --pairs input; kept for its
#    tests and as the pairs-mode example).
# 3. calib/calib.yaml: `naograsp calibrate --captures calib/captures --joints calib/captures/joints.csv`.
#
# Usage: scripts/make-calib-set.sh [path/to/naograsp]   (default: build/apps/naograsp)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
app="${1:-$root/build/apps/naograsp}"
[ -x "$app" ] || { echo "make-calib-set.sh: $app is not an executable (build first, or pass the naograsp path)" >&2; exit 2; }
mkdir -p "$root/calib/captures"
cd "$root"

# --- 1. the capture set ---------------------------------------------------------------------------------
python3 - "$app" calib/captures <<'PY'
import json, math, os, random, subprocess, sys
app, out = sys.argv[1], sys.argv[2]
random.seed(20261214)
offset = [0.03, 0.0, 0.0]           # marker centre in the hand frame (m); pass as --marker-offset
radius = 0.02
cam_pos, look_at = [0.80, -0.10, 0.40], [0.17, -0.10, -0.02]   # the canonical pose of clouds/README.md

def fk(q_deg):
    j = json.loads(subprocess.check_output([app, "fk", "--arm", "right", "--json", "--deg"] + ["%.6f" % v for v in q_deg]))
    p, R = j["position_m"], j["rotation"]
    return [p[r] + sum(R[3 * r + c] * offset[c] for c in range(3)) for r in range(3)]

def camera_frame(p):  # optical frame of the look-at camera: z toward look_at, x = image right, y = image down
    z = [look_at[i] - cam_pos[i] for i in range(3)]; n = math.sqrt(sum(v * v for v in z)); z = [v / n for v in z]
    up = [0.0, 0.0, 1.0]
    x = [z[1] * up[2] - z[2] * up[1], z[2] * up[0] - z[0] * up[2], z[0] * up[1] - z[1] * up[0]]
    n = math.sqrt(sum(v * v for v in x)); x = [v / n for v in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    d = [p[i] - cam_pos[i] for i in range(3)]
    return [sum(a * b for a, b in zip(ax, d)) for ax in (x, y, z)]

def in_view(p, margin_px=40):
    c = camera_frame(p)
    if c[2] < 0.55: return False
    u, v = 525 * c[0] / c[2] + 319.5, 525 * c[1] / c[2] + 239.5
    return margin_px <= u <= 639 - margin_px and margin_px <= v <= 479 - margin_px

# Candidates: in-limit joints (deg) with the marker in front of the torso, above the table height, in view.
cands = []
while len(cands) < 150:
    q = [random.uniform(-45, 60), random.uniform(-70, 0), random.uniform(-90, 90), random.uniform(10, 85)]
    m = fk(q)
    if m[0] > 0.06 and m[2] > -0.02 and in_view(m):
        cands.append((q, m))
# Spread: farthest-point sampling in the torso frame, starting from the first candidate.
chosen = [cands[0]]
while len(chosen) < 14:
    best = max(cands, key=lambda c: min(math.dist(c[1], s[1]) for s in chosen))
    chosen.append(best)
# The arm raised forward-up: the marker is above the camera's field of view.
q_up = [-85.0, -10.0, 0.0, 10.0]
m_up = fk(q_up)
assert not in_view(m_up, 0), m_up
chosen.append((q_up, m_up))

with open(os.path.join(out, "joints.csv"), "w") as f:
    f.write("# Joint log of the simulated calibration capture set (scripts/make-calib-set.sh): right arm, degrees.\n")
    f.write("# Marker: green sphere, radius 0.02 m, centre at (0.03, 0, 0) m in the hand frame.\n")
    f.write("capture,shoulder_pitch_deg,shoulder_roll_deg,elbow_yaw_deg,elbow_roll_deg\n")
    for k, (q, m) in enumerate(chosen, 1):
        name = "capture_%02d" % k
        f.write("%s.pcd,%s\n" % (name, ",".join("%.6f" % v for v in q)))
        with open(os.path.join(out, name + ".yaml"), "w") as s:
            s.write("# Calibration capture %d (scripts/make-calib-set.sh): the marker at FK(joints.csv line) + offset.\n" % k)
            s.write("name: %s\n" % name)
            s.write("camera:\n  T_torso_camera: {position_m: [0.80, -0.10, 0.40], look_at_m: [0.17, -0.10, -0.02]}\n")
            s.write("# Out of view, behind the Kinect (the scene format needs a table): the capture shows the marker alone.\n")
            s.write("table: {name: table, center_m: [1.60, -0.10, -0.30], size_m: [0.20, 0.20, 0.05], rgb: [205, 200, 190]}\n")
            s.write("objects:\n  - {name: marker, shape: sphere, center_m: [%.9f, %.9f, %.9f], radius_m: %.3f, "
                    "rgb: [40, 190, 70], target: true}\n" % (m[0], m[1], m[2], radius))
PY
n=$(ls calib/captures/capture_*.yaml | wc -l)
for k in $(seq -w 1 "$n"); do
  "$app" simulate "calib/captures/capture_$k.yaml" --out "calib/captures/capture_$k.pcd" --seed $((100 + 10#$k)) --compressed
done

# --- 2. synthetic pairs (the --pairs example) ----------------------------------------------------------
tmp="$root/calib/.pairs_canonical.csv.tmp$$"
python3 - "$tmp" <<'PY'
import math, random, sys
random.seed(20261213)
# T_torso_camera of clouds/README.md (rotation rows, translation).
R = [[0.000000, 0.554700, -0.832050], [1.0, 0.0, 0.0], [0.0, -0.832050, -0.554700]]
t = [0.80, -0.10, 0.40]
def to_camera(p):  # R^T (p - t)
    d = [p[i] - t[i] for i in range(3)]
    return [sum(R[r][c] * d[r] for r in range(3)) for c in range(3)]
with open(sys.argv[1], "w") as f:
    f.write("# synthetic common points for the canonical simulated camera (scripts/make-calib-set.sh, seed 20261213)\n")
    f.write("kx,ky,kz,rx,ry,rz\n")
    for _ in range(15):
        p = [random.uniform(0.05, 0.30), random.uniform(-0.30, 0.05), random.uniform(-0.02, 0.25)]
        c = to_camera(p)
        z = c[2]
        axial = 0.0012 + 0.0019 * max(z - 0.4, 0.0) ** 2
        lateral = 0.4 * z / 525.0
        c = [c[0] + random.gauss(0, lateral), c[1] + random.gauss(0, lateral), c[2] + random.gauss(0, axial)]
        p = [x + random.gauss(0, 0.0003) for x in p]
        f.write(",".join("%.6f" % v for v in c + p) + "\n")
PY
mv "$tmp" "$root/calib/pairs_canonical.csv"

# --- 3. the calibration the main job uses, from the captures ---------------------------------------------
"$app" calibrate --captures calib/captures --joints calib/captures/joints.csv --marker-offset 0.03,0,0 \
  --marker-radius 0.02 --out calib/calib.yaml

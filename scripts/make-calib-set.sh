#!/usr/bin/env bash
# Makes calib/pairs_canonical.csv and calib/calib.yaml: SYNTHETIC common points (not a capture set) for the
# canonical simulated camera pose of clouds/README.md, so that the simulated scenes have a matching calibration.
# 15 points over the NAO's right-arm workspace (torso frame) are seen by the camera with the Kinect v1 noise of
# the simulator (axial 1.2 mm + 1.9 mm/m^2 (z - 0.4)^2, lateral 0.4 px), the torso points get 0.3 mm; the
# seed is fixed. Then `naograsp calibrate` solves for T_torso_camera.
# Usage: scripts/make-calib-set.sh [path/to/naograsp]   (default: build/apps/naograsp)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
app="${1:-$root/build/apps/naograsp}"
[ -x "$app" ] || { echo "make-calib-set.sh: $app is not an executable (build first, or pass the naograsp path)" >&2; exit 2; }
mkdir -p "$root/calib"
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
cd "$root"
"$app" calibrate --pairs calib/pairs_canonical.csv --out calib/calib.yaml

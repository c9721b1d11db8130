#!/usr/bin/env bash
# The ROS 2 loop (configs/ros2-sim.toml: the simulated ROS 2 robot, the ROS 2 drive
# and camera) beside the native pipeline (configs/sim.toml), run alternately on the
# same machine from each start pose, RUNS times each; prints a Markdown table of the
# outcome, the final error, the wall time and the per-stage latency, and writes
# every summary into OUT.
#
#   scripts/ros2-vs-native.sh [RUNS] [OUT]      (defaults: 3, target/ros2-vs-native)
#
# The ROS 2 runs go through scripts/in-netns.sh (DDS multicasts; needs root or user
# namespaces). Build first: cargo build --release --workspace --bins
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
out="${2:-target/ros2-vs-native}"
mkdir -p "$out"
poses=("2,1,0.3pi" "1,1,0.3pi" "2,4,0.7pi")
for pose in "${poses[@]}"; do
  for ((k = 1; k <= runs; k++)); do
    for pipeline in native ros2; do
      name="${pipeline}_${pose//,/_}_$k"
      echo "run $name" >&2
      if [ "$pipeline" = native ]; then
        target/release/vservo run --config configs/sim.toml --initial "$pose" --until-converged \
          --json "$out/$name.json" --out "$out/$name" >/dev/null 2>&1 || true
      else
        scripts/in-netns.sh target/release/vservo run --config configs/ros2-sim.toml --initial "$pose" --until-converged \
          --json "$out/$name.json" --out "$out/$name" >/dev/null 2>&1 || true
      fi
    done
  done
done
python3 - "$out" "$runs" "${poses[@]}" <<'PY'
import json, sys, statistics
out, runs, poses = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
stages = ["camera", "vision", "control", "control_to_drive", "end_to_end"]
print("| start | pipeline | run | outcome | error (cm / deg) | wall (s) | " + " | ".join(f"{s} p50/p99 (ms)" for s in stages) + " |")
print("|---|---|---|---|---|---|" + "---|" * len(stages))
for pose in poses:
    for k in range(1, runs + 1):
        for p in ["native", "ros2"]:
            name = f"{p}_{pose.replace(',', '_')}_{k}"
            try:
                s = json.load(open(f"{out}/{name}.json"))
            except Exception as e:
                print(f"| ({pose}) | {p} | {k} | no summary ({e}) |")
                continue
            lat = {l["stage"]: l for l in s.get("latency", [])}
            cells = [f'{lat[x]["p50_ms"]:.2f} / {lat[x]["p99_ms"]:.2f}' if x in lat else "-" for x in stages]
            print(f'| ({pose}) | {p} | {k} | {s["outcome"]} | {100 * s["position_error_m"]:.2f} / {s["heading_error_deg"]:.3f} | {s["wall_time_s"]:.1f} | ' + " | ".join(cells) + " |")
PY

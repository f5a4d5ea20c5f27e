#!/usr/bin/env bash
# The main job, called by `./vdcbus demo BUILD_DIR [args]`.
# Until the hardware-in-the-loop harness lands, it runs the exactness check: the distributed
# VDC law's torques on the bundled demo6 arm for a few states.
set -euo pipefail
build="$1"; shift || true
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
states=$(mktemp /tmp/vdcbus-demo-states.XXXXXX.csv)
trap 'rm -f "$states"' EXIT
{
  echo "q1,q2,q3,q4,q5,q6,qd1,qd2,qd3,qd4,qd5,qd6,qdd1,qdd2,qdd3,qdd4,qdd5,qdd6"
  echo "0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0"
  echo "0.5,-0.3,0.8,0.1,-0.6,0.2,0.4,0.2,-0.3,0.5,0.1,-0.2,1.0,-0.5,0.3,0.2,-1.0,0.4"
  echo "1.2,0.7,-0.9,1.5,0.3,-1.1,-0.8,0.6,0.9,-0.4,0.7,0.3,-2.0,1.5,0.5,-0.7,0.9,-1.3"
} > "$states"
echo "vdc-dynamics --robot robots/demo6.yaml --states (3 states): torques in N·m"
"$build/bin/vdc-dynamics" --robot "$top/robots/demo6.yaml" --states "$states" "$@"

#!/usr/bin/env bash
# The main job, called by `./vdcbus demo BUILD_DIR [args]`: the whole system over real sockets.
# vdc-hil builds a bus of network namespaces joined by a bridge (vdcbr0), runs the virtual
# 6-module arm, one vdc-moduled per module and vdc-master at 1 kHz for 10 s, prints the
# summary, writes the JSON and the plot, and tears everything down (docs/hil.md).
# Extra arguments go to vdc-hil (e.g. --controller ctc, --perturb 0.3, --clock lockstep).
set -euo pipefail
build="$1"; shift || true
[ "$(id -u)" = 0 ] || { echo "vdcbus demo: vdc-hil needs root (network namespaces, veth, bridge): run it with sudo" >&2; exit 1; }
out="${VDCBUS_DEMO_OUT:-$build/demo}"
mkdir -p "$out"
echo "vdc-hil --robot robots/demo6.yaml --rate 1000 --duration 10 (watch the bus: tcpdump -i vdcbr0 ether proto 0x88b5)"
status=0
"$build/bin/vdc-hil" --robot "$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/robots/demo6.yaml" --rate 1000 --duration 10 \
  --json "$out/hil.json" --plot "$out/hil.png" "$@" || status=$?
echo "summary: $out/hil.json   plot: $out/hil.png"
exit "$status"

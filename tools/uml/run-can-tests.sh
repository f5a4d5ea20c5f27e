#!/usr/bin/env bash
# run-can-tests.sh: run a CAN test binary on vcan interfaces, natively when this kernel has
# SocketCAN and vcan (and we are root), otherwise inside User-Mode Linux (run-in-uml.sh).
#
#   tools/uml/run-can-tests.sh TEST_BINARY [ARG...]
#
# The binary reads the interface names from VDC_CAN_FD_IF (mtu 72) and VDC_CAN_CLASSIC_IF
# (mtu 16). Exit status: the binary's; 77 (CTest SKIP_RETURN_CODE) only when neither native
# vcan nor linux.uml exists. A failed guest run is a failure, never a skip.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[ $# -ge 1 ] || { echo "usage: run-can-tests.sh TEST_BINARY [ARG...]" >&2; exit 2; }
bin="$1"; shift

native_ok() {
  [ "$(id -u)" = 0 ] || return 1
  modprobe -q can-raw 2>/dev/null || [ -d /sys/module/can_raw ] || return 1
  modprobe -q vcan 2>/dev/null || [ -d /sys/module/vcan ] || return 1
  ip link add dev "vdcprobe$$" type vcan 2>/dev/null || return 1
  ip link del dev "vdcprobe$$"
}

if [ "${VDC_CAN_FORCE_UML:-0}" != 1 ] && native_ok; then
  fd_if="vdcfd$$"; cl_if="vdccl$$"
  # Stale interfaces of runs that died: vdcfd<pid>/vdccl<pid> whose pid is gone.
  for i in $(ip -o link show type vcan 2>/dev/null | sed -n 's/^[0-9]*: \(vdc\(fd\|cl\)[0-9]*\).*/\1/p'); do
    pid=${i#vdc??}; kill -0 "$pid" 2>/dev/null || ip link del dev "$i" 2>/dev/null || true
  done
  trap 'ip link del dev "$fd_if" 2>/dev/null; ip link del dev "$cl_if" 2>/dev/null' EXIT
  ip link add dev "$fd_if" type vcan && ip link set "$fd_if" mtu 72 && ip link set up "$fd_if"
  ip link add dev "$cl_if" type vcan && ip link set "$cl_if" mtu 16 && ip link set up "$cl_if"
  echo "run-can-tests.sh: native vcan ($fd_if, $cl_if)" >&2
  set +e
  VDC_CAN_FD_IF="$fd_if" VDC_CAN_CLASSIC_IF="$cl_if" "$bin" "$@"
  exit $?
fi

if [ -n "${LINUX_UML:-}" ] || command -v linux.uml >/dev/null 2>&1; then
  exec "$here/run-in-uml.sh" --can --timeout "${VDC_UML_TIMEOUT:-150}" \
    --env VDC_CAN_FD_IF=vcan0 --env VDC_CAN_CLASSIC_IF=vcan1 --env GTEST_COLOR="${GTEST_COLOR:-no}" -- "$bin" "$@"
fi

echo "run-can-tests.sh: SKIP: this kernel has no SocketCAN/vcan (or we are not root) and" \
     "linux.uml is not installed (apt-get install user-mode-linux)" >&2
exit 77

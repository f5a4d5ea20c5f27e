#!/usr/bin/env bash
# run-in-uml.sh: run one command inside a User-Mode Linux guest whose root file system is the
# host's / (hostfs), so binaries built on the host run unchanged, and exit with its status.
#
#   tools/uml/run-in-uml.sh [--timeout SEC] [--mem SIZE] [--can] [--env NAME=VALUE]... -- CMD [ARG...]
#
#   --timeout SEC   kill the guest after SEC seconds (default 120); the run then fails
#   --mem SIZE      guest memory (default 512M); backed by a file in UML_TMPDIR
#   --can           load can, can-raw, can-dev, vcan and create vcan0 (mtu 72, CAN FD) and
#                   vcan1 (mtu 16, classic CAN), both up
#   --env N=V       export N=V in the guest (the guest starts with an empty environment)
#
# Environment: LINUX_UML (default: linux.uml on PATH), UML_TMPDIR (where UML keeps its memory
# file; default /dev/shm if writable, else /tmp).
# Exit status: the command's, as written by the guest to a status file on hostfs (UML's own
# exit code does not carry it); 3 if linux.uml is missing; 1 if the guest never reported
# (boot failure, crash or timeout).
set -euo pipefail

timeout_s=120
mem=512M
can=0
envs=()
while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) timeout_s="$2"; shift 2 ;;
    --mem) mem="$2"; shift 2 ;;
    --can) can=1; shift ;;
    --env) envs+=("$2"); shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "run-in-uml.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ $# -gt 0 ] || { echo "run-in-uml.sh: no command given (usage: run-in-uml.sh [options] -- CMD [ARG...])" >&2; exit 2; }

uml="${LINUX_UML:-$(command -v linux.uml || true)}"
if [ -z "$uml" ] || [ ! -x "$uml" ]; then
  echo "run-in-uml.sh: linux.uml not found: install it with \`apt-get install user-mode-linux\`" >&2
  exit 3
fi

if [ -z "${UML_TMPDIR:-}" ]; then
  if [ -d /dev/shm ] && [ -w /dev/shm ]; then UML_TMPDIR=/dev/shm; else UML_TMPDIR=/tmp; fi
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/vdc-uml.XXXXXX")
umltmp=$(mktemp -d "$UML_TMPDIR/vdc-uml-mem.XXXXXX")
cleanup() { rm -rf "$work" "$umltmp"; }
trap cleanup EXIT

status="$work/status"
guest="$work/init.sh"
q() { printf '%q ' "$@"; }
{
  echo '#!/bin/sh'
  echo '# PID 1 of the UML guest (written by tools/uml/run-in-uml.sh).'
  echo 'export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin'
  echo 'export HOME=/root'
  echo 'mount -t proc proc /proc; mount -t sysfs sys /sys'
  echo 'mount -t tmpfs tmpfs /run 2>/dev/null'
  echo 'ip link set lo up'
  echo "report() { echo \"\$1\" > $(q "$status"); sync; poweroff -f; echo o > /proc/sysrq-trigger; }"
  if [ "$can" = 1 ]; then
    cat <<'GUEST'
m=/usr/lib/uml/modules/$(uname -r)/kernel
if [ ! -d "$m" ]; then echo "uml guest: no modules for kernel $(uname -r) under /usr/lib/uml/modules" >&2; report 125; fi
for k in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
  insmod "$m/$k" || { echo "uml guest: insmod $m/$k failed" >&2; report 125; }
done
ip link add dev vcan0 type vcan && ip link set vcan0 mtu 72 && ip link set up vcan0 &&
ip link add dev vcan1 type vcan && ip link set vcan1 mtu 16 && ip link set up vcan1 ||
  { echo "uml guest: creating vcan0/vcan1 failed" >&2; report 125; }
GUEST
  fi
  for e in "${envs[@]}"; do echo "export $(q "$e")"; done
  echo "cd $(q "$PWD") || report 126"
  echo "$(q "$@")"
  echo 'report $?'
} > "$guest"
chmod +x "$guest"

echo "run-in-uml.sh: booting $uml (mem=$mem, timeout ${timeout_s}s)" >&2
set +e
TMPDIR="$umltmp" timeout --kill-after=5 "$timeout_s" "$uml" mem="$mem" rootfstype=hostfs rootflags=/ rw \
  init="$guest" con=null con0=fd:0,fd:1 quiet </dev/null
uml_rc=$?
set -e
# UML leaves the terminal in raw mode on some consoles; keep CTest logs readable.
[ -t 1 ] && stty sane 2>/dev/null || true
if [ ! -s "$status" ]; then
  if [ "$uml_rc" = 124 ] || [ "$uml_rc" = 137 ]; then
    echo "run-in-uml.sh: the guest did not finish within ${timeout_s}s (killed); no status" >&2
  else
    echo "run-in-uml.sh: the guest exited ($uml_rc) without reporting a status: boot or init failed" >&2
  fi
  exit 1
fi
rc=$(cat "$status")
echo "run-in-uml.sh: guest command exited with $rc" >&2
exit "$rc"

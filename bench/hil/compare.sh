#!/usr/bin/env bash
# bench/hil/compare.sh: run vdc-hil in several configurations, interleaved run by run (so the
# machine's drift hits every configuration alike), and print one line per run and the median
# of each configuration. Needs root.
#
#   bench/hil/compare.sh [-b BUILD_DIR] [-n RUNS] [-o OUT_DIR] -- 'LABEL|vdc-hil args' ...
#   bench/hil/compare.sh -n 3 -- 'default|--modules 12 --duration 30' \
#                                'awake|--modules 12 --duration 30 --keep-cpus-awake'
#
# Columns: completed (exit 0), cycles, missed deadlines, comm p50/p99/max (µs), lost replies
# (% of 2 replies per module per cycle), the four-exchange floor p50 when the run measured it
# and comm p50 / floor p50. Every run's JSON stays in OUT_DIR.
set -uo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build="$top/build"; runs=3; out=""
while getopts "b:n:o:h" opt; do
  case $opt in
    b) build=$OPTARG ;;
    n) runs=$OPTARG ;;
    o) out=$OPTARG ;;
    h) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) exit 2 ;;
  esac
done
shift $((OPTIND - 1))
[ "${1:-}" = "--" ] && shift
[ $# -gt 0 ] || { echo "compare.sh: give at least one 'LABEL|args' configuration (-h for help)" >&2; exit 2; }
command -v jq >/dev/null || { echo "compare.sh: needs jq (./vdcbus deps)" >&2; exit 1; }
[ -n "$out" ] || out=$(mktemp -d /tmp/vdc-hil-compare.XXXXXX)
mkdir -p "$out"
hil="$build/bin/vdc-hil"
[ -x "$hil" ] || { echo "compare.sh: no $hil (build first: ./vdcbus build)" >&2; exit 1; }

line() {  # label run json
  jq -r --arg l "$1" --arg r "$2" '
    def lostpct: if .cycles > 0 then (100 * .lost_replies.total / (2 * .modules * .cycles)) else null end;
    [$l, $r, (.exit_code == 0), .cycles, .missed_deadlines, (.comm_us.p50 | floor), (.comm_us.p99 | floor),
     (.comm_us.max | floor), ((lostpct // 0) * 1000 | round / 1000),
     ((.floor.four_exchanges.p50_us // null) | if . then floor else "-" end),
     (if .floor.four_exchanges.p50_us then (.comm_us.p50 / .floor.four_exchanges.p50_us * 100 | round / 100) else "-" end)]
    | @tsv' "$3"
}

printf "%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n" config run ok cycles missed p50 p99 max lost% floor ratio
for ((r = 1; r <= runs; r++)); do
  for cfg in "$@"; do
    label=${cfg%%|*}; args=${cfg#*|}
    json="$out/$label-$r.json"
    # shellcheck disable=SC2086
    "$hil" $args --quiet --json "$json" >/dev/null 2>"$out/$label-$r.err"
    if [ -s "$json" ]; then line "$label" "$r" "$json"; else echo -e "$label\t$r\tno report: $(tail -1 "$out/$label-$r.err")"; fi
  done
done
echo "# medians"
for cfg in "$@"; do
  label=${cfg%%|*}
  jq -s -r --arg l "$label" '
    def med(f): map(f) | sort | .[(length - 1) / 2 | floor];
    [$l, "n=\(length)", "ok \(map(select(.exit_code == 0)) | length)", "p50 \(med(.comm_us.p50) | floor)",
     "p99 \(med(.comm_us.p99) | floor)", "lost% \(med(100 * .lost_replies.total / (2 * .modules * ([.cycles,1]|max))) * 1000 | round / 1000)",
     "missed \(med(.missed_deadlines))"] | @tsv' "$out/$label"-*.json 2>/dev/null
done
echo "# JSON reports in $out"

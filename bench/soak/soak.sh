#!/usr/bin/env bash
# soak.sh: load held (issue 13, point 6). Streams FRAMES frames through
# `manitrack-track --stream` from a pipe and checks that memory stays flat, that the
# per-frame latency p99 stays under 1 ms, and that no frame is lost or duplicated.
#
#   bench/soak/soak.sh --bin DIR --model MODEL.mtm --sensors SENSORS.csv --frames N --out DIR
#
#  * The input is SENSORS.csv (e.g. manitrack-synth output) repeated with rewritten frame numbers
#    0..N-1 (repeat_frames.py), written into a FIFO that the tracker reads as stdin.
#  * The tracker's stdout goes through a second FIFO to check_stream.py, which checks the frame
#    column of every output line (0..N-1, each once, in order) and samples the tracker's
#    /proc/<pid>/status (VmRSS, VmHWM = peak RSS so far) at 10 k, 100 k and every million frames.
#  * Latency is the tracker's own per-frame timing (--stream): steady_clock from the moment a
#    line has been read to the moment its output line has been written and flushed (parse +
#    filter step + format + write), kept in a fixed-size histogram (engine/app latency.hpp);
#    the time spent waiting for input is not included. The tracker also reports the CPU time of its
#    thread per frame (its own cost, without the time it waited for a core on a shared machine).
#    The pass criterion is the wall-clock p99. /usr/bin/time -v gives the final peak RSS.
#  * The generator and the checker run at nice 10 (they take a fraction of a core); the tracker is
#    single-threaded. Run it from a copy of bin/ and lib/ (docs/results.md "Soak").
# Exit status: 0 when every check passed, 1 when one failed (the reason is printed).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BIN= MODEL= SENSORS= FRAMES= OUT=
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) BIN=$2; shift 2 ;;
    --model) MODEL=$2; shift 2 ;;
    --sensors) SENSORS=$2; shift 2 ;;
    --frames) FRAMES=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for v in BIN MODEL SENSORS FRAMES OUT; do
  [ -n "${!v}" ] || { echo "soak.sh: --$(echo "$v" | tr A-Z a-z) is required (see --help)" >&2; exit 2; }
done
[ -x "$BIN/manitrack-track" ] || { echo "soak.sh: no executable $BIN/manitrack-track" >&2; exit 2; }
mkdir -p "$OUT"
rm -f "$OUT/in.fifo" "$OUT/out.fifo"
mkfifo "$OUT/in.fifo" "$OUT/out.fifo"

# Readers first: opening a FIFO blocks until its other end is opened too.
rm -f "$OUT/track.pid"
nice -n 10 python3 "$HERE/check_stream.py" "$FRAMES" "$OUT/track.pid" < "$OUT/out.fifo" > "$OUT/check.log" 2>&1 &
checker=$!
nice -n 10 python3 "$HERE/repeat_frames.py" "$SENSORS" "$FRAMES" > "$OUT/in.fifo" &
gen=$!
/usr/bin/time -v -o "$OUT/time.txt" "$BIN/manitrack-track" --model "$MODEL" --sensors - --stream \
  < "$OUT/in.fifo" > "$OUT/out.fifo" 2> "$OUT/track.err" &
timer=$!
# The tracker is the child of /usr/bin/time; its pid is what check_stream.py samples.
trk=
for _ in $(seq 200); do
  trk=$(pgrep -P "$timer" || true)
  [ -n "$trk" ] && break
  sleep 0.05
done
[ -n "$trk" ] && echo "$trk" > "$OUT/track.pid"
echo "soak: $FRAMES frames, tracker pid ${trk:-unknown}, $(date -u +%FT%TZ), load average $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores; progress: $OUT/check.log" | tee "$OUT/soak.log"
set +e
wait "$checker"; check_rc=$?
wait "$timer"; track_rc=$?
wait "$gen"; gen_rc=$?
set -e
cat "$OUT/check.log" >> "$OUT/soak.log"
cat "$OUT/check.log"
rm -f "$OUT/in.fifo" "$OUT/out.fifo"
cat "$OUT/track.err" | tee -a "$OUT/soak.log"
peak=$(sed -n 's/^\s*Maximum resident set size (kbytes): //p' "$OUT/time.txt")
wall=$(sed -n 's/^\s*Elapsed (wall clock) time.*: //p' "$OUT/time.txt")
user=$(sed -n 's/^\s*User time (seconds): //p' "$OUT/time.txt")
sys=$(sed -n 's/^\s*System time (seconds): //p' "$OUT/time.txt")
echo "tracker: exit $track_rc, peak RSS ${peak} kB (/usr/bin/time), wall $wall, user ${user} s, sys ${sys} s" | tee -a "$OUT/soak.log"
fail=0
[ "$gen_rc" -eq 0 ] || { echo "soak: FAILED: the generator exited with $gen_rc" | tee -a "$OUT/soak.log"; fail=1; }
[ "$track_rc" -eq 0 ] || { echo "soak: FAILED: manitrack-track exited with $track_rc" | tee -a "$OUT/soak.log"; fail=1; }
[ "$check_rc" -eq 0 ] || { echo "soak: FAILED: the frame column check failed" | tee -a "$OUT/soak.log"; fail=1; }
p99=$(sed -n 's/^latency per frame over [0-9]* frames: .*p99 \([0-9.]*\) ms,.*/\1/p' "$OUT/track.err")
cpu_p99=$(sed -n 's/^CPU time per frame over [0-9]* frames: .*p99 \([0-9.]*\) ms,.*/\1/p' "$OUT/track.err")
echo "latency: p99 ${p99:-?} ms wall clock, ${cpu_p99:-?} ms CPU time of the tracker's thread; load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/soak.log"
if [ -z "$p99" ]; then
  echo "soak: FAILED: the tracker reported no latency" | tee -a "$OUT/soak.log"; fail=1
elif ! awk -v p="$p99" 'BEGIN { exit !(p < 1.0) }'; then
  echo "soak: FAILED: latency p99 $p99 ms is not under 1 ms" | tee -a "$OUT/soak.log"; fail=1
fi
# Flat memory: the peak at the last checkpoint is within 5 % (or 2 MB) of the peak at 100 k frames.
awk '/^checkpoint/ { split($2, f, "="); split($4, h, "="); if (f[2] == 100000) base = h[2]; last = h[2]; lastf = f[2] }
     END { if (base == "" || last < 0) exit 0;
           grow = last - base; lim = (base * 0.05 > 2048) ? base * 0.05 : 2048;
           printf "memory: VmHWM %d kB at 100000 frames, %d kB at %d frames (+%d kB, limit +%d kB)\n", base, last, lastf, grow, lim;
           exit !(grow <= lim) }' "$OUT/soak.log" | tee -a "$OUT/soak.log" \
  || { echo "soak: FAILED: memory grew" | tee -a "$OUT/soak.log"; fail=1; }
[ "$fail" -eq 0 ] && echo "soak: passed" | tee -a "$OUT/soak.log"
exit "$fail"

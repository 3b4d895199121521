#!/usr/bin/env python3
"""check_stream.py FRAMES PID|PIDFILE [CHECKPOINT...] < tracker-output

Reads manitrack-track's output CSV (docs/formats.md "Tracker output") from stdin and checks it
end to end: a header that starts with 'frame,', then exactly FRAMES lines whose frame cells are
0, 1, ..., FRAMES - 1 in order (no frame lost, duplicated or reordered). When the count of
lines read reaches a CHECKPOINT (default 10000 100000 1000000 2000000 ... every million), it
samples /proc/PID/status (VmRSS: resident now; VmHWM: peak resident so far) of the tracker and
prints one line:
    checkpoint frames=1000000 VmRSS_kB=... VmHWM_kB=... seconds=... frames_per_s=...
Exit status 0 when every frame arrived once and in order, 1 otherwise (the first problem is
printed). Nothing is stored per frame. PIDFILE (a path): a file holding the pid, read when the
first checkpoint is reached (so the checker can be started before the tracker exists).
"""
import sys
import time


def resolve_pid(arg: str) -> int:
    if arg.isdigit():
        return int(arg)
    try:
        with open(arg, encoding="ascii") as f:
            return int(f.read().strip() or -1)
    except (OSError, ValueError):
        return -1


def status(pid: int) -> dict:
    out = {}
    if pid < 0:
        return out
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key in ("VmRSS", "VmHWM"):
                    out[key] = int(value.split()[0])
    except OSError:
        pass  # the tracker has exited (the last checkpoint may come after its exit)
    return out


def main() -> int:
    if len(sys.argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    frames, pid_arg = int(sys.argv[1]), sys.argv[2]
    pid = -1
    checkpoints = sorted(int(c) for c in sys.argv[3:]) or sorted(
        {10_000, 100_000} | set(range(1_000_000, frames + 1, 1_000_000)))
    checkpoints = [c for c in checkpoints if c <= frames]
    stdin = sys.stdin.buffer
    header = stdin.readline()
    if not header.startswith(b"frame,"):
        print(f"check_stream.py: expected a header 'frame,...', found {header[:60]!r}", file=sys.stderr)
        return 1
    expected = 0
    next_cp = 0
    start = time.monotonic()
    for line in stdin:
        comma = line.find(b",")
        cell = line[:comma] if comma >= 0 else line.strip()
        try:
            frame = int(cell)
        except ValueError:
            print(f"check_stream.py: line {expected + 2}: frame cell {cell[:40]!r} is not an integer", file=sys.stderr)
            return 1
        if frame != expected:
            what = "duplicated or reordered" if frame < expected else f"lost ({frame - expected} frame(s) missing)"
            print(f"check_stream.py: line {expected + 2}: frame {frame}, expected {expected}: {what}", file=sys.stderr)
            return 1
        expected += 1
        if next_cp < len(checkpoints) and expected == checkpoints[next_cp]:
            next_cp += 1
            if pid < 0:
                pid = resolve_pid(pid_arg)
            s = status(pid)
            secs = time.monotonic() - start
            print(f"checkpoint frames={expected} VmRSS_kB={s.get('VmRSS', -1)} VmHWM_kB={s.get('VmHWM', -1)} "
                  f"seconds={secs:.1f} frames_per_s={expected / max(secs, 1e-9):.0f}", flush=True)
    if expected != frames:
        print(f"check_stream.py: {expected} frames arrived, expected {frames}", file=sys.stderr)
        return 1
    print(f"frames: all {frames} arrived once, in order (0 .. {frames - 1})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

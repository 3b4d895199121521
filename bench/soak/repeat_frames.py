#!/usr/bin/env python3
"""repeat_frames.py SENSORS_CSV FRAMES: a sensor stream of FRAMES frames on stdout.

Cycles over the data lines of SENSORS_CSV (a manitrack-synth sensors.csv, docs/formats.md
"Sensor CSV") and rewrites the first cell, the frame number, to 0, 1, ..., FRAMES - 1, so that
the tracker's output can be checked end to end for lost or duplicated frames
(check_stream.py). Comment and blank lines of the source are dropped. The writes block when
the pipe is full, so the generator runs at the tracker's pace and holds nothing in memory
beyond the source file.
"""
import sys


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    path, frames = sys.argv[1], int(sys.argv[2])
    if frames < 1:
        print(f"repeat_frames.py: FRAMES must be >= 1, got {frames}", file=sys.stderr)
        return 2
    header, rows = None, []
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.rstrip("\r\n")
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            if header is None:
                header = line
                continue
            comma = line.find(",")
            if comma < 0:
                print(f"repeat_frames.py: {path}: a data line without a comma: {line[:60]!r}", file=sys.stderr)
                return 1
            rows.append(line[comma:])  # everything after the frame cell, with its comma
    if header is None or not header.startswith("frame,"):
        print(f"repeat_frames.py: {path}: expected a header 'frame,...', found {header!r}", file=sys.stderr)
        return 1
    if not rows:
        print(f"repeat_frames.py: {path}: no data lines", file=sys.stderr)
        return 1
    out = sys.stdout
    out.write(header + "\n")
    n = len(rows)
    # Blocks of lines per write: one write() per line would cost more CPU than the tracker.
    block = []
    for t in range(frames):
        block.append(f"{t}{rows[t % n]}\n")
        if len(block) == 256:
            out.write("".join(block))
            block.clear()
    out.write("".join(block))
    out.flush()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:
        # The tracker stopped reading (it failed): its own message says why.
        sys.exit(1)

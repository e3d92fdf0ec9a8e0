#!/usr/bin/env python3
"""What the recorder's MCAP writer costs a message, against ``mcap.writer.Writer``.

Usage: ``scripts/bench_mcap_writer.py [--messages 200000] [--repeats 5]``. Writes the default
run's traffic, a sensor block's and an estimate's CDR bytes for each block, to an in-memory
file with each writer (64 KiB uncompressed chunks, as ``BagWriter`` writes them), and prints
the best of the repeats in microseconds of CPU a message, and their ratio measured in the
same run. Both files are checked to be the same bytes. Figures, not a test
(docs/performance.md).
"""
from __future__ import annotations

import argparse
import io
import time

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

from bench_graph import load, machine  # noqa: E402
from mcap.writer import CompressionType, Writer  # noqa: E402

from nanopos_bringup.bag import _CHUNK_BYTES  # noqa: E402
from nanopos_bringup.mcap_writer import McapWriter  # noqa: E402

SENSOR_BYTES = 4 + 8 + 800     # encapsulation, stamp, a 30-sample block's fields
ESTIMATE_BYTES = 4 + 8 + 150


def write(writer, keywords: bool, n_messages: int) -> float:
    """CPU seconds to write ``n_messages`` (alternately sensor and estimate) and finish."""
    writer.start(profile="ros2", library="bench")
    kw = {"name": "x/msg/X", "encoding": "ros2msg", "data": b""}
    schema = writer.register_schema(**kw) if keywords else writer.register_schema(*kw.values())
    channels = []
    for topic in ("/x/sensor", "/x/estimate"):
        kw = {"topic": topic, "message_encoding": "cdr", "schema_id": schema, "metadata": {}}
        channels.append(writer.register_channel(**kw) if keywords
                        else writer.register_channel(*kw.values()))
    payloads = (bytes(SENSOR_BYTES), bytes(ESTIMATE_BYTES))
    start = time.process_time()
    for k in range(n_messages):
        log_ns = 1_000_000 * (k // 2)
        if keywords:
            writer.add_message(channels[k % 2], log_time=log_ns, data=payloads[k % 2],
                               publish_time=log_ns, sequence=k // 2)
        else:
            writer.add_message(channels[k % 2], log_ns, payloads[k % 2], log_ns, k // 2)
    writer.finish()
    return time.process_time() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--messages", type=int, default=200000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"machine: {machine()}; {load()}")
    best = {"mcap.writer.Writer": float("inf"), "McapWriter": float("inf")}
    files = {}
    for _ in range(args.repeats):      # alternately, so that a drift in speed hits both
        for name in best:
            stream = io.BytesIO()
            writer = (Writer(stream, chunk_size=_CHUNK_BYTES, compression=CompressionType.NONE)
                      if name == "mcap.writer.Writer" else McapWriter(stream, _CHUNK_BYTES))
            seconds = write(writer, name == "mcap.writer.Writer", args.messages)
            best[name] = min(best[name], seconds)
            files[name] = stream.getvalue()
    same = files["mcap.writer.Writer"] == files["McapWriter"]
    for name, seconds in best.items():
        print(f"  {name:20s} {seconds / args.messages * 1e6:6.2f} us a message "
              f"(best of {args.repeats}, {args.messages} messages)")
    print(f"  ratio {best['mcap.writer.Writer'] / best['McapWriter']:.2f}; "
          f"the files are {'the same bytes' if same else 'DIFFERENT'}")
    print(f"  {load()}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())

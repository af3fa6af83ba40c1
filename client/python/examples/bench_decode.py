#!/usr/bin/env python3
"""Client-side decode rate of Edit frames in Python: Draco (deformclient._codec plus the numpy
state bookkeeping) against raw float32, on a scenario streamed through a running deformd.
Prints, per codec, the bits per vertex on the wire and the frames per second that applying the
frames to the state takes alone (the solve and the network are timed apart, in the round-trip
rate).

    python3 client/python/examples/bench_decode.py ../shared/scenarios/armadillo-wave.json \
        --method laplacian --frames 60
"""
import argparse
import os
import sys
import time

from deformclient import Client, DeformError, add_connection_arguments, load_scenario


def run(client, session_id, frames, codec):
    """Streams `frames` with `codec`; returns (bits per vertex, decode frames/s, round-trip frames/s)."""
    decode_seconds = 0.0
    wire_bytes = 0
    with client.edit(session_id, codec=codec) as edit:
        apply = edit.grid.apply

        def timed_apply(message):
            nonlocal decode_seconds
            start = time.perf_counter()
            ok = apply(message)
            decode_seconds += time.perf_counter() - start
            return ok

        edit.grid.apply = timed_apply  # this instance only: time the decoding alone
        start = time.perf_counter()
        for targets in frames:
            frame = edit.update(targets)
            edit.positions  # what a script would use: float64 positions of the state
            wire_bytes += frame.payload_bytes
        round_trip = time.perf_counter() - start
        n = frame.vertex_count
    return 8 * wire_bytes / (len(frames) * n), len(frames) / decode_seconds, len(frames) / round_trip


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario")
    add_connection_arguments(ap)  # --server, --token, --tls-ca, ... as deformctl's
    ap.add_argument("--method", default="laplacian")
    ap.add_argument("--frames", type=int, default=60)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    frames = sc.frames[:args.frames]
    try:
        with Client.from_arguments(args) as client:
            session = client.create_session(sc.mesh, method=args.method, groups=sc.groups)
            print(f"{os.path.basename(sc.mesh)}: {session.vertex_count} vertices, {len(frames)} frames, {args.method}")
            for codec in ("draco", "raw"):
                bits, decode_rate, round_trip = run(client, session.session_id, frames, codec)
                print(f"  {codec:5}  {bits:5.1f} bits/vertex  decode {decode_rate:7.0f} frames/s  "
                      f"round trip {round_trip:5.0f} frames/s")
            client.close_session(session.session_id)
    except DeformError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

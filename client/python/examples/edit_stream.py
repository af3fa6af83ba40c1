#!/usr/bin/env python3
"""Stream a scenario through an Edit session: Draco frames decoded into numpy positions, the
integer state checked against the server's checksum on every frame; prints the bits per vertex
on the wire and the client's decode rate.

    python3 client/python/examples/edit_stream.py ../shared/scenarios/knight-dance.json \
        --method arap --iterations 2 --out knight-last.npy

Needs the installed package (client/python/README.md).
"""
import argparse
import sys
import time

import numpy as np

from deformclient import Client, DeformError, add_connection_arguments, load_scenario


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario JSON (mesh, groups, frames)")
    add_connection_arguments(ap)  # --server, --token, --tls-ca, ... as deformctl's
    ap.add_argument("--method", default="arap")
    ap.add_argument("--iterations", type=int, default=0, help="per frame (0 = the method's option)")
    ap.add_argument("--codec", default="draco", choices=["draco", "raw"])
    ap.add_argument("--frames", type=int, default=0, help="play this many frames (0 = all)")
    ap.add_argument("--out", help="save the last positions as a .npy file")
    args = ap.parse_args()

    sc = load_scenario(args.scenario)
    if sc.controls:
        print("error: a scenario of control points (cage, lattice): use deformctl replay", file=sys.stderr)
        return 1
    frames = sc.frames[:args.frames] if args.frames > 0 else sc.frames
    try:
        with Client.from_arguments(args) as client:
            session = client.create_session(sc.mesh, method=args.method, groups=sc.groups)
            wire_bytes = 0
            start = time.perf_counter()
            with client.edit(session.session_id, codec=args.codec, iterations=args.iterations) as edit:
                for targets in frames:
                    frame = edit.update(targets)
                    wire_bytes += frame.payload_bytes
                positions = edit.positions
            seconds = time.perf_counter() - start
            client.close_session(session.session_id)
    except (DeformError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    # update() only returns frames whose checksum matched: the state is the server's.
    n = session.vertex_count
    print(f"{len(frames)} frames, state exact: {8 * wire_bytes / (len(frames) * n):.1f} bits per vertex "
          f"({args.codec}), {len(frames) / seconds:.0f} frames/s round trip")
    if args.out:
        np.save(args.out, positions)
        print(f"wrote {args.out} ({positions.shape[0]} x 3 float64)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

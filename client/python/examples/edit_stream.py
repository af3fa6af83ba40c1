#!/usr/bin/env python3
"""Stream a scenario through an Edit session: Draco frames decoded into numpy positions, the
integer state checked against the server's checksum on every frame; prints the bits per vertex
on the wire and the client's decode rate.

    python3 client/python/examples/edit_stream.py ../shared/scenarios/knight-dance.json \
        --method arap --iterations 2 --out knight-last.npy

Needs the installed package (client/python/README.md).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from deformclient import Client, DeformError, affine


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario JSON (mesh, groups, frames)")
    ap.add_argument("--server", default="127.0.0.1:50051")
    ap.add_argument("--token", help="bearer token (default: $DEFORM_TOKEN)")
    ap.add_argument("--tls-ca", help="PEM CA of the server's certificate: connect with TLS")
    ap.add_argument("--method", default="arap")
    ap.add_argument("--iterations", type=int, default=0, help="per frame (0 = the method's option)")
    ap.add_argument("--codec", default="draco", choices=["draco", "raw"])
    ap.add_argument("--frames", type=int, default=0, help="play this many frames (0 = all)")
    ap.add_argument("--out", help="save the last positions as a .npy file")
    args = ap.parse_args()

    with open(args.scenario) as f:
        sc = json.load(f)
    mesh = sc["mesh"] if os.path.isabs(sc["mesh"]) else os.path.join(
        os.path.dirname(os.path.dirname(os.path.abspath(args.scenario))), sc["mesh"])
    groups = [(g["name"], "fixed" if g["motion"] == "fixed" else "handle", g["vertices"]) for g in sc["groups"]]
    frames = sc["frames"][:args.frames] if args.frames > 0 else sc["frames"]
    try:
        with Client(args.server, token=args.token, tls_ca=args.tls_ca) as client:
            session = client.create_session(mesh, method=args.method, groups=groups)
            wire_bytes = 0
            start = time.perf_counter()
            with client.edit(session.session_id, codec=args.codec, iterations=args.iterations) as edit:
                for targets in frames:
                    frame = edit.update({name: affine(m) for name, m in targets.items()})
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

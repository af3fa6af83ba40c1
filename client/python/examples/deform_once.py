#!/usr/bin/env python3
"""A scripted call: deform a scenario's mesh at its last frame with one Deform call.

    python3 client/python/examples/deform_once.py ../shared/scenarios/knight-dance.json \
        --out knight.obj

--out writes the deformed mesh with its faces, in the format of its extension (.obj, .ply or
.drc), as the server returns it. Needs the installed package (client/python/README.md).
"""
import argparse
import json
import os
import sys

from deformclient import Client, DeformError, affine


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario JSON (mesh, groups, frames)")
    ap.add_argument("--server", default="127.0.0.1:50051")
    ap.add_argument("--token", help="bearer token (default: $DEFORM_TOKEN)")
    ap.add_argument("--tls-ca", help="PEM CA of the server's certificate: connect with TLS")
    ap.add_argument("--method", default="arap")
    ap.add_argument("--iterations", type=int, default=0)
    ap.add_argument("--out", help="write the deformed mesh (.obj, .ply or .drc), faces included")
    args = ap.parse_args()

    with open(args.scenario) as f:
        sc = json.load(f)
    # A scenario's mesh path is relative to the folder holding scenarios/ (its grandparent).
    mesh = sc["mesh"] if os.path.isabs(sc["mesh"]) else os.path.join(
        os.path.dirname(os.path.dirname(os.path.abspath(args.scenario))), sc["mesh"])
    groups = [(g["name"], "fixed" if g["motion"] == "fixed" else "handle", g["vertices"]) for g in sc["groups"]]
    targets = {}
    for frame in sc["frames"]:  # every moving group at its newest matrix
        targets.update({name: affine(m) for name, m in frame.items()})
    output_format = os.path.splitext(args.out)[1].lstrip(".").lower() if args.out else None
    try:
        with Client(args.server, token=args.token, tls_ca=args.tls_ca) as client:
            result = client.deform(mesh, groups, targets, method=args.method,
                                   iterations=args.iterations, output_format=output_format)
    except (DeformError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    p = result.positions
    print(f"{len(p)} vertices deformed with {args.method} in {result.stats.solve_ms:.1f} ms; "
          f"bounding box {p.min(axis=0)} .. {p.max(axis=0)}")
    if args.out:
        with open(args.out, "wb") as f:
            f.write(result.mesh)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

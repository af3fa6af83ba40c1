#!/usr/bin/env python3
"""A scripted call: deform a scenario's mesh at its last frame with one Deform call.

    python3 client/python/examples/deform_once.py ../shared/scenarios/knight-dance.json \
        --out knight.obj

--out writes the deformed mesh with its faces, in the format of its extension (.obj, .ply or
.drc), as the server returns it. Needs the installed package (client/python/README.md).
"""
import argparse
import os
import sys

from deformclient import Client, DeformError, add_connection_arguments, load_scenario


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", help="scenario JSON (mesh, groups, frames)")
    add_connection_arguments(ap)  # --server, --token, --tls-ca, ... as deformctl's
    ap.add_argument("--method", default="arap")
    ap.add_argument("--iterations", type=int, default=0)
    ap.add_argument("--out", help="write the deformed mesh (.obj, .ply or .drc), faces included")
    args = ap.parse_args()

    sc = load_scenario(args.scenario)
    if sc.controls:
        print("error: a scenario of control points (cage, lattice): use deformctl deform", file=sys.stderr)
        return 1
    output_format = os.path.splitext(args.out)[1].lstrip(".").lower() if args.out else None
    try:
        with Client.from_arguments(args) as client:
            result = client.deform(sc.mesh, sc.groups, sc.final_targets(), method=args.method,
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

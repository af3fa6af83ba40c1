#!/usr/bin/env python3
"""Renders planar (2-D) meshes as one SVG picture, side by side: each panel a mesh written by
`deformctl replay --out` (OBJ), optionally with a cage polygon drawn over it.

Used for the README's pictures of the free-form methods on a planar scenario (no display or
OpenGL needed); the 3-D pictures come from the viewer (issue 18).

  scripts/render_svg.py --out docs/woody-cage.svg \
      --panel "rest" rest.obj --cage cage.obj \
      --panel "mvc" mvc.obj --cage bent-cage.obj ...
"""
import argparse
import sys


def read_obj(path):
    """Vertices (x, y) and faces (0-based, polygons fan-split) of an OBJ file."""
    vertices, faces = [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices.append((float(parts[1]), float(parts[2])))
            elif parts[0] == "f":
                ids = [int(p.split("/")[0]) for p in parts[1:]]
                ids = [i - 1 if i > 0 else len(vertices) + i for i in ids]
                faces.append(ids)
    return vertices, faces


def cage_polygon(path):
    """The cage's outline: its single polygon face, or its vertices in file order."""
    vertices, faces = read_obj(path)
    if len(faces) == 1:
        return [vertices[i] for i in faces[0]]
    return vertices


def parse_panels(argv):
    """--panel TITLE MESH [--cage CAGE] ... in order."""
    panels, i = [], 0
    while i < len(argv):
        if argv[i] == "--panel" and i + 2 < len(argv) + 1:
            panels.append({"title": argv[i + 1], "mesh": argv[i + 2], "cage": None})
            i += 3
        elif argv[i] == "--cage" and panels:
            panels[-1]["cage"] = argv[i + 1]
            i += 2
        else:
            sys.exit(f"render_svg: unexpected argument '{argv[i]}'")
    return panels


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", required=True, help="SVG file to write")
    p.add_argument("--width", type=float, default=220, help="width of one panel, px")
    args, rest = p.parse_known_args()
    panels = parse_panels(rest)
    if not panels:
        sys.exit("render_svg: give at least one --panel TITLE MESH")
    loaded = []
    for panel in panels:
        v, f = read_obj(panel["mesh"])
        cage = cage_polygon(panel["cage"]) if panel["cage"] else []
        loaded.append((panel["title"], v, f, cage))
    # One scale for every panel, so that shapes compare.
    xs = [x for _, v, _, c in loaded for x, _ in v + c]
    ys = [y for _, v, _, c in loaded for _, y in v + c]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    pad = 0.04 * max(x1 - x0, y1 - y0)
    x0, x1, y0, y1 = x0 - pad, x1 + pad, y0 - pad, y1 + pad
    scale = args.width / (x1 - x0)
    height = (y1 - y0) * scale
    title_h = 18
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{args.width * len(loaded):.0f}" '
        f'height="{height + title_h:.0f}" font-family="sans-serif" font-size="13">',
        '<rect width="100%" height="100%" fill="white"/>',
    ]

    def pt(x, y, k):
        return f"{k * args.width + (x - x0) * scale:.1f},{title_h + (y1 - y) * scale:.1f}"

    for k, (title, v, faces, cage) in enumerate(loaded):
        out.append(f'<text x="{k * args.width + args.width / 2:.0f}" y="13" '
                   f'text-anchor="middle">{title}</text>')
        out.append('<g fill="#9db8d9" stroke="#2d4f7c" stroke-width="0.3">')
        for face in faces:
            out.append('<polygon points="' + " ".join(pt(*v[i], k) for i in face) + '"/>')
        out.append("</g>")
        if cage:
            out.append('<polygon fill="none" stroke="#c0392b" stroke-width="1.2" points="' +
                       " ".join(pt(x, y, k) for x, y in cage) + '"/>')
            out.append('<g fill="#c0392b">')
            for x, y in cage:
                cx, cy = pt(x, y, k).split(",")
                out.append(f'<circle cx="{cx}" cy="{cy}" r="2"/>')
            out.append("</g>")
    out.append("</svg>")
    with open(args.out, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()

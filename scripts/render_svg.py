#!/usr/bin/env python3
"""Renders planar (2-D) meshes as one SVG picture, side by side: each panel a mesh written by
`deformctl replay --out` (OBJ), optionally with a cage polygon drawn over it, its triangles
coloured by how far each is from a rotated copy of its rest shape, and a scenario's constrained
vertices marked.

Used for the README's pictures of the planar methods (no display or OpenGL needed); the 3-D
pictures come from the viewer.

  scripts/render_svg.py --out docs/woody-cage.svg \
      --panel "rest" rest.obj --cage cage.obj \
      --panel "mvc" mvc.obj --cage bent-cage.obj ...
  scripts/render_svg.py --out docs/woody-rigidity.svg \
      --panel "laplacian" lap.obj --rest woody.obj --handles woody-2d-drag.json ...

--rest REST: fill each triangle by its rigidity error against REST (same vertex order): the
least-squares distance to the best rotated and translated copy of the rest triangle, divided by
the rest triangle's spread about its centroid (tests/core/arap2d's measure), on a log scale from
1e-3 (pale) to 1 (dark red); the panel's title gets the mean. --handles SCENARIO: the
scenario's groups' vertices as dots, fixed in blue, moving in orange.
"""
import argparse
import json
import math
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


def rigidity_error(rest, moved, face):
    """Distance of a triangle to a rotated, translated copy of its rest shape (module doc)."""
    cp = [sum(rest[i][d] for i in face) / 3 for d in (0, 1)]
    cx = [sum(moved[i][d] for i in face) / 3 for d in (0, 1)]
    pp = xx = a = b = 0.0
    for i in face:
        px, py = rest[i][0] - cp[0], rest[i][1] - cp[1]
        qx, qy = moved[i][0] - cx[0], moved[i][1] - cx[1]
        pp += px * px + py * py
        xx += qx * qx + qy * qy
        a += px * qx + py * qy
        b += px * qy - py * qx
    return max(0.0, pp + xx - 2 * math.hypot(a, b)) / pp if pp > 0 else 0.0


# Rigidity colours: log10(error) from LOG_LOW (pale blue-grey) to LOG_HIGH (dark red).
LOG_LOW, LOG_HIGH = -3.0, 0.0
PALE, MID, DARK = (0xe8, 0xee, 0xf4), (0xf3, 0x9c, 0x12), (0x8e, 0x1b, 0x10)


def rigidity_colour(error):
    t = (math.log10(max(error, 1e-12)) - LOG_LOW) / (LOG_HIGH - LOG_LOW)
    t = min(1.0, max(0.0, t))
    lo, hi, u = (PALE, MID, 2 * t) if t < 0.5 else (MID, DARK, 2 * t - 1)
    return "#" + "".join(f"{round(l + (h - l) * u):02x}" for l, h in zip(lo, hi))


def parse_panels(argv):
    """--panel TITLE MESH [--cage CAGE] [--rest REST] [--handles SCENARIO] ... in order."""
    panels, i = [], 0
    while i < len(argv):
        if argv[i] == "--panel" and i + 2 < len(argv):
            panels.append({"title": argv[i + 1], "mesh": argv[i + 2], "cage": None, "rest": None,
                           "handles": None})
            i += 3
        elif argv[i] in ("--cage", "--rest", "--handles") and panels and i + 1 < len(argv):
            panels[-1][argv[i][2:]] = argv[i + 1]
            i += 2
        else:
            sys.exit(f"render_svg: unexpected argument '{argv[i]}' (see --help)")
    return panels


def scenario_handles(path, vertex_count):
    """(vertex, colour) for every vertex of the scenario's groups."""
    with open(path) as f:
        scenario = json.load(f)
    out = []
    for group in scenario.get("groups", []):
        colour = "#2e6fd8" if group.get("motion") == "fixed" else "#e67e22"
        for v in group.get("vertices", []):
            if not 0 <= v < vertex_count:
                sys.exit(f"render_svg: {path}: vertex {v} of group '{group.get('name')}' is not "
                         f"in a mesh of {vertex_count} vertices")
            out.append((v, colour))
    return out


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
        fills, title = None, panel["title"]
        if panel["rest"]:
            rest, _ = read_obj(panel["rest"])
            if len(rest) != len(v):
                sys.exit(f"render_svg: {panel['rest']} has {len(rest)} vertices, "
                         f"{panel['mesh']} {len(v)}")
            errors = [rigidity_error(rest, v, face[:3]) for face in f]
            fills = [rigidity_colour(e) for e in errors]
            title += f" (mean {sum(errors) / max(1, len(errors)):.3f})"
        handles = scenario_handles(panel["handles"], len(v)) if panel["handles"] else []
        loaded.append((title, v, f, cage, fills, handles))
    # One scale for every panel, so that shapes compare.
    xs = [x for _, v, _, c, _, _ in loaded for x, _ in v + c]
    ys = [y for _, v, _, c, _, _ in loaded for _, y in v + c]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    pad = 0.04 * max(x1 - x0, y1 - y0)
    x0, x1, y0, y1 = x0 - pad, x1 + pad, y0 - pad, y1 + pad
    scale = args.width / (x1 - x0)
    height = (y1 - y0) * scale
    title_h = 18
    legend_h = 34 if any(fills for _, _, _, _, fills, _ in loaded) else 0
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{args.width * len(loaded):.0f}" '
        f'height="{height + title_h + legend_h:.0f}" font-family="sans-serif" font-size="13">',
        '<rect width="100%" height="100%" fill="white"/>',
    ]

    def pt(x, y, k):
        return f"{k * args.width + (x - x0) * scale:.1f},{title_h + (y1 - y) * scale:.1f}"

    for k, (title, v, faces, cage, fills, handles) in enumerate(loaded):
        out.append(f'<text x="{k * args.width + args.width / 2:.0f}" y="13" '
                   f'text-anchor="middle">{title}</text>')
        out.append('<g fill="#9db8d9" stroke="#2d4f7c" stroke-width="0.3">')
        for j, face in enumerate(faces):
            fill = f' fill="{fills[j]}"' if fills else ""
            out.append(f'<polygon{fill} points="' + " ".join(pt(*v[i], k) for i in face) + '"/>')
        out.append("</g>")
        for i, colour in handles:
            cx, cy = pt(*v[i], k).split(",")
            out.append(f'<circle cx="{cx}" cy="{cy}" r="1.6" fill="{colour}"/>')
        if cage:
            out.append('<polygon fill="none" stroke="#c0392b" stroke-width="1.2" points="' +
                       " ".join(pt(x, y, k) for x, y in cage) + '"/>')
            out.append('<g fill="#c0392b">')
            for x, y in cage:
                cx, cy = pt(x, y, k).split(",")
                out.append(f'<circle cx="{cx}" cy="{cy}" r="2"/>')
            out.append("</g>")
    if legend_h:
        # The colour scale: 1e-3 .. 1, log.
        y = title_h + height + 6
        x, w = 24.0, min(260.0, args.width * len(loaded) - 48)
        out.append('<defs><linearGradient id="rigidity">' + "".join(
            f'<stop offset="{t:.2f}" stop-color="{rigidity_colour(10 ** (LOG_LOW + t * (LOG_HIGH - LOG_LOW)))}"/>'
            for t in (0.0, 0.25, 0.5, 0.75, 1.0)) + "</linearGradient></defs>")
        out.append(f'<rect x="{x}" y="{y}" width="{w}" height="10" fill="url(#rigidity)"/>')
        for e in range(int(LOG_LOW), int(LOG_HIGH) + 1):
            tx = x + w * (e - LOG_LOW) / (LOG_HIGH - LOG_LOW)
            out.append(f'<text x="{tx:.0f}" y="{y + 24}" text-anchor="middle" '
                       f'font-size="11">{10.0 ** e:g}</text>')
        out.append(f'<text x="{x + w + 8}" y="{y + 10}" font-size="11">distance to a rotated rest '
                   "triangle</text>")
    out.append("</svg>")
    with open(args.out, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()

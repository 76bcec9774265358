#!/usr/bin/env python3
"""Mitsuba 3's ray intersections judged by ulpray's exact answer.

Exports ulpray's case families (`ulpray report --export`), maps each case
whose shape Mitsuba 3 has (sphere, cylinder, disk, triangle mesh) onto a
Mitsuba scene exactly, traces the case's rays with `scene.ray_intersect` in
the `scalar_rgb` variant, writes the answers in `ulpray trace`'s output
contract, and judges them with `ulpray judge --cases`, beside ulpray's own
qform, watertight, f64-qform and certified methods on the same cases and
columns.

    python3 -m venv /tmp/mi && /tmp/mi/bin/pip install mitsuba==3.9.1
    cargo build --release
    /tmp/mi/bin/python scripts/judge-mitsuba.py --rays 400 --seed 1

A case is mapped only where Mitsuba's shape is exactly the pbrt-v3 shape of
the case file (checked in rationals on the file's f32 numbers); any other is
listed with the reason and not judged. See docs/judging-other-renderers.md.
"""

import argparse
import os
import re
import shutil
import struct
import subprocess
import sys
from fractions import Fraction

PINNED = "3.9.1"

# the families whose shapes Mitsuba 3 has: the quadric families (spheres,
# cylinders, disks among their shapes) and the triangle mesh families
FAMILIES = [
    "random", "near_surface", "far_origin", "grazing", "axis_parallel",
    "apex", "clip_boundary", "extreme_values", "scale", "transforms",
    "tri_random", "edge_vertex", "far_mesh", "mixed_magnitude", "sliver",
]

HEADER = "ray,hit,t,px,py,pz,nx,ny,nz,shape,prim"


def f32(x):
    """x rounded to the nearest f32, as a Python float."""
    return struct.unpack("f", struct.pack("f", x))[0]


def exact_f32(q):
    """Whether the rational q is an f32 (finite)."""
    try:
        x = f32(float(q))
    except (OverflowError, struct.error):
        return False
    return Fraction(x) == q


class Unmapped(Exception):
    """A case Mitsuba cannot be given exactly; the message says why."""


def tokens(text):
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        yield from re.findall(r'"[^"]*"|\[|\]|[^\s\[\]"]+', line)


def parse_case(text):
    """The catalog's subset of pbrt-v3: WorldBegin, one Transform, one
    Shape and its parameters. Returns (matrix rows, shape name, params),
    with every number an f32 read exactly; anything else is Unmapped."""
    ts = list(tokens(text))
    k = 0
    transform = None
    shapes = []
    while k < len(ts):
        t = ts[k]
        if t in ("WorldBegin", "WorldEnd"):
            k += 1
        elif t == "Transform":
            if ts[k + 1] != "[" or ts[k + 18] != "]":
                raise Unmapped("a Transform that is not 16 numbers")
            v = [f32(float(x)) for x in ts[k + 2:k + 18]]
            # pbrt-v3's Transform lists the matrix column by column
            transform = [[v[j * 4 + i] for j in range(4)] for i in range(4)]
            k += 19
        elif t == '"' or t.startswith('"'):
            raise Unmapped(f"a stray string {t}")
        elif t == "Shape":
            name = ts[k + 1].strip('"')
            k += 2
            params = {}
            while k < len(ts) and ts[k].startswith('"'):
                typ, pname = ts[k].strip('"').split()
                k += 1
                if ts[k] == "[":
                    end = ts.index("]", k)
                    vals = ts[k + 1:end]
                    k = end + 1
                else:
                    vals = [ts[k]]
                    k += 1
                if typ in ("float", "point", "point3", "normal", "normal3"):
                    vals = [f32(float(x)) for x in vals]
                elif typ == "integer":
                    vals = [int(x) for x in vals]
                params[pname] = (typ, vals)
            shapes.append((name, params))
        else:
            raise Unmapped(f"the directive {t}, which the mapping does not read")
    if len(shapes) != 1:
        raise Unmapped(f"{len(shapes)} shapes (the mapping takes one)")
    if transform is None:
        transform = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    if transform[3] != [0.0, 0.0, 0.0, 1.0]:
        raise Unmapped("a projective transform")
    name, params = shapes[0]
    return transform, name, params


def value(params, name, default):
    return params[name][1][0] if name in params else default


def uniform_scale(m):
    """s where the matrix's linear part is exactly s times the identity."""
    s = m[0][0]
    for i in range(3):
        for j in range(3):
            if m[i][j] != (s if i == j else 0.0):
                return None
    return s if s > 0 else None


def matrix(rows):
    import mitsuba as mi
    return mi.ScalarTransform4f([list(map(float, r)) for r in rows])


def map_case(text):
    """The Mitsuba shape of a case file, as a load_dict entry, and the pbrt
    text of the case as judged (a disk's hole closed: Mitsuba's disk has
    none), or Unmapped."""
    m, name, params = parse_case(text)
    unknown = set(params) - {
        "sphere": {"radius", "zmin", "zmax", "phimax"},
        "cylinder": {"radius", "zmin", "zmax", "phimax"},
        "disk": {"height", "radius", "innerradius", "phimax"},
        "trianglemesh": {"P", "indices"},
    }.get(name, set(params))
    if name not in ("sphere", "cylinder", "disk", "trianglemesh"):
        raise Unmapped(f"no Mitsuba shape for '{name}'")
    if unknown:
        raise Unmapped(f"{name} parameters {sorted(unknown)} the mapping does not take")
    phimax = value(params, "phimax", 360.0)
    if name != "trianglemesh" and phimax < 360.0:
        raise Unmapped(f"a partial {name} (phimax {phimax}): Mitsuba's {name} is whole")
    if name == "sphere":
        r = value(params, "radius", 1.0)
        zmin, zmax = value(params, "zmin", -r), value(params, "zmax", r)
        if min(zmin, zmax) > -r or max(zmin, zmax) < r:
            raise Unmapped("a sphere clipped in z: Mitsuba's sphere is whole")
        s = uniform_scale(m)
        if s is None:
            raise Unmapped("a transform other than a uniform scale and a translation: Mitsuba's sphere is a centre and a radius")
        radius = Fraction(s) * Fraction(r)
        if not exact_f32(radius):
            raise Unmapped("a scaled radius that is not an f32")
        centre = [m[0][3], m[1][3], m[2][3]]
        return {"type": "sphere", "center": centre, "radius": float(radius)}, text
    if name == "cylinder":
        if uniform_scale(m) is None:
            raise Unmapped("a transform other than a uniform scale and a translation: Mitsuba's cylinder takes no shear or non-uniform scale")
        r = value(params, "radius", 1.0)
        z0, z1 = value(params, "zmin", -1.0), value(params, "zmax", 1.0)
        z0, z1 = min(z0, z1), max(z0, z1)
        return {
            "type": "cylinder",
            "p0": [0.0, 0.0, z0],
            "p1": [0.0, 0.0, z1],
            "radius": r,
            "to_world": matrix(m),
        }, text
    if name == "disk":
        h, r = value(params, "height", 0.0), value(params, "radius", 1.0)
        # to_world = M · translate(0, 0, h) · scale(r, r, 1), exactly
        rows = []
        for i in range(3):
            li = [Fraction(x) for x in m[i][:3]]
            row = [li[0] * Fraction(r), li[1] * Fraction(r), li[2],
                   Fraction(m[i][3]) + li[2] * Fraction(h)]
            if not all(exact_f32(q) for q in row):
                raise Unmapped("a disk whose object-to-world matrix is not f32 numbers")
            rows.append([float(q) for q in row])
        rows.append([0.0, 0.0, 0.0, 1.0])
        judged = text
        if value(params, "innerradius", 0.0) > 0.0:
            judged, n = re.subn(r'"float innerradius" \[[^\]]*\]', '"float innerradius" [ 0 ]', text)
            if n != 1:
                raise Unmapped("a disk whose innerradius the mapping cannot close")
        return {"type": "disk", "to_world": matrix(rows)}, judged
    # a triangle mesh: pbrt-v3 moves its vertices to world space in f32, by
    # its own arithmetic; only meshes given in world space are mapped
    if any(m[i][j] != (1.0 if i == j else 0.0) for i in range(3) for j in range(4)):
        raise Unmapped("a mesh under a transform (pbrt-v3 rounds its vertices into world space)")
    return {"type": "mesh", "P": params["P"][1], "indices": params["indices"][1]}, text


def mitsuba_scene(entry):
    import drjit as dr
    import mitsuba as mi
    if entry["type"] != "mesh":
        return mi.load_dict({"type": "scene", "shape": entry})
    p, idx = entry["P"], entry["indices"]
    mesh = mi.Mesh("case", vertex_count=len(p) // 3, face_count=len(idx) // 3,
                   has_vertex_normals=False, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = dr.scalar.ArrayXf(p)
    params["faces"] = dr.scalar.ArrayXu(idx)
    params.update()
    return mi.load_dict({"type": "scene", "shape": mesh})


def read_rays(path):
    rays = []
    with open(path) as f:
        lines = [l.strip() for l in f if l.strip() and not l.startswith("#")]
    head = lines[0].split(",")
    for l in lines[1:]:
        v = dict(zip(head, l.split(",")))
        o = [f32(float(v[c])) for c in ("ox", "oy", "oz")]
        d = [f32(float(v[c])) for c in ("dx", "dy", "dz")]
        tmax = f32(float(v.get("tmax", "inf") or "inf"))
        rays.append((o, d, tmax))
    return rays


def trace(scene, rays):
    import mitsuba as mi
    out = [HEADER]
    for k, (o, d, tmax) in enumerate(rays):
        ray = mi.Ray3f(o=mi.Point3f(*o), d=mi.Vector3f(*d))
        ray.maxt = tmax
        si = scene.ray_intersect(ray)
        if not si.is_valid():
            out.append(f"{k},0" + "," * 9)
            continue
        p, n = [float(x) for x in si.p], [float(x) for x in si.n]
        # trace's contract: the shape's id (the case's one shape is 1) and
        # the triangle's index in the file's order
        prim = int(si.prim_index) if scene.shapes()[0].is_mesh() else 0
        row = [str(k), "1", repr(float(si.t))] + [repr(x) for x in p + n] + ["1", str(prim)]
        out.append(",".join(row))
    return "\n".join(out) + "\n"


def condensed(table, program):
    """The judge table, one row a family and shape: the program's
    disagreements by kind and t error, and each method's total beside."""
    rows = [l.strip("| \n").split(" | ") for l in table.splitlines() if l.startswith("| ")]
    head, body = rows[0], [r for r in rows[1:] if not r[0].startswith("---")]
    col = {h: i for i, h in enumerate(head)}
    keys, by = [], {}
    for r in body:
        k = (r[0], r[1])
        if k not in by:
            keys.append(k)
            by[k] = {}
        by[k][r[2]] = r
    methods = [p for p in by[keys[0]] if p != program]
    kinds = ["false hit", "false miss", "triangle", "t", "point", "normal", "any"]
    out = ["| family | shape | rays | exact hits | " + " | ".join(kinds)
           + " | t median | t max | " + " | ".join(f"{m} any" for m in methods) + " |",
           "| --- | --- |" + " ---: |" * (2 + len(kinds) + 2 + len(methods))]
    for k in keys:
        m = by[k].get(program)
        if m is None:
            continue
        cells = [k[0], k[1], m[col["rays"]], m[col["exact hits"]]]
        cells += [m[col[c]] for c in kinds] + [m[col["t median"]], m[col["t max"]]]
        cells += [by[k][x][col["any"]] if x in by[k] else "–" for x in methods]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=400, help="rays per shape and family")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", default="target/judge-mitsuba", help="folder for the cases, the answers and the table")
    ap.add_argument("--ulpray", default="target/release/ulpray", help="the ulpray binary (cargo build --release)")
    ap.add_argument("--families", default=",".join(FAMILIES))
    args = ap.parse_args()

    try:
        import mitsuba as mi
    except ImportError:
        sys.exit(f"Mitsuba 3 is not installed here: pip install mitsuba=={PINNED}")
    if mi.__version__ != PINNED:
        sys.exit(f"Mitsuba {mi.__version__} is installed; this table is of {PINNED}: pip install mitsuba=={PINNED}")
    mi.set_variant("scalar_rgb")
    if not os.access(args.ulpray, os.X_OK):
        sys.exit(f"no ulpray binary at {args.ulpray}: cargo build --release")

    work = args.work
    marker = os.path.join(work, ".judge-mitsuba")
    if os.path.isdir(work) and os.listdir(work) and not os.path.exists(marker):
        sys.exit(f"{work} is not empty and was not made by this script: give --work a new folder")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    open(marker, "w").close()
    exported, cases, answers = (os.path.join(work, x) for x in ("exported", "cases", "mitsuba"))
    export = [args.ulpray, "report", "--rays", str(args.rays), "--seed", str(args.seed),
              "--families", args.families, "--out", os.path.join(work, "report"), "--export", exported]
    if subprocess.run(export, stdout=subprocess.DEVNULL).returncode != 0:
        sys.exit(f"{' '.join(export)} failed")
    unmapped, adapted, mapped, zero_t = [], [], 0, {}
    for family in sorted(os.listdir(exported)):
        for f in sorted(os.listdir(os.path.join(exported, family))):
            if not f.endswith(".pbrt"):
                continue
            case = f[:-5]
            src = os.path.join(exported, family, f)
            with open(src) as fh:
                text = fh.read()
            try:
                entry, judged = map_case(text)
                scene = mitsuba_scene(entry)
            except Unmapped as e:
                unmapped.append((f"{family}/{case}", str(e)))
                continue
            if judged != text:
                adapted.append(f"{family}/{case}")
            for d in (cases, answers):
                os.makedirs(os.path.join(d, family), exist_ok=True)
            with open(os.path.join(cases, family, f), "w") as fh:
                fh.write(judged)
            shutil.copy(src[:-5] + ".csv", os.path.join(cases, family, case + ".csv"))
            rays = read_rays(src[:-5] + ".csv")
            answered = trace(scene, rays)
            zeros = sum(1 for l in answered.splitlines()[1:] if l.split(",")[2] in ("0.0", "-0.0"))
            if zeros:
                zero_t[family] = zero_t.get(family, 0) + zeros
            with open(os.path.join(answers, family, case + ".csv"), "w") as fh:
                fh.write(f"# Mitsuba {PINNED} scalar_rgb, scene.ray_intersect\n")
                fh.write(answered)
            mapped += 1
    command = [args.ulpray, "judge", "--cases", cases, "--answers-dir", answers,
               "--program", f"mitsuba-{PINNED}", "--methods", "qform,watertight,f64-qform,certified",
               "-o", os.path.join(work, "wrong")]
    judged = subprocess.run(command, capture_output=True, text=True)
    if judged.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{judged.stderr}")
    table = judged.stdout
    by_reason = {}
    for c, why in unmapped:
        by_reason.setdefault(why, []).append(c)
    report = [f"# Mitsuba {PINNED} (scalar_rgb) judged by ulpray\n\n",
              f"`python3 scripts/judge-mitsuba.py --rays {args.rays} --seed {args.seed}`\n\n",
              f"{mapped} cases mapped, {len(unmapped)} not; {len(adapted)} disks judged with "
              f"their hole closed (innerradius 0: Mitsuba's disk has none).\n",
              f"Mitsuba's hits at t = 0 exactly (a ray starting on the surface; pbrt-v3's "
              f"rays exclude t = 0): {', '.join(f'{f} {n}' for f, n in sorted(zero_t.items())) or 'none'}.\n\n",
              f"Mitsuba's disagreements with the exact answer by kind, beside each ulpray method's "
              f"rays with any disagreement on the same columns (t, point and normal within "
              f"4 ulps and 1e-3 rad; t error in f32 ulps of the exact t):\n\n",
              condensed(table, f"mitsuba-{PINNED}"),
              f"\nThe whole table of `ulpray judge --cases`:\n\n", table,
              f"\nNot mapped ({len(unmapped)} cases):\n"]
    for why, cs in sorted(by_reason.items(), key=lambda x: -len(x[1])):
        fams = sorted({c.split("/")[0] for c in cs})
        report.append(f"- {why}: {len(cs)} cases ({', '.join(fams)})\n")
    out = os.path.join(work, "table.md")
    with open(out, "w") as fh:
        fh.write("".join(report))
    sys.stdout.write("".join(report))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()

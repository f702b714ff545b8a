#!/usr/bin/env python3
"""Writes crypt.gltf, the safe-path game's third level, from the map below.

    python3 example_game/assets/make_level.py        # rewrites example_game/assets/crypt.gltf

Only the standard library is used. The file is glTF 2.0 with one embedded
base64 buffer and KHR_lights_punctual lights, marked up for the game by node
names (see example_game/src/level/gltf.rs):

  start, exit, floor_*, shrine_*, hazard_pit_*, hazard_water_*, hazard_spikes_*
  torch_*                         point light that flickers and sways
  lighthouse_* speed=W            head turning about +Y, its child spot is the beam
  guard_* speed=V, guard_*_end    guard walking between the two nodes, child spot lamp
  chain_* amplitude=A period=T    pivot swinging about +X, the lamp hangs below it
  level difficulty=3

Light intensities are the game's unitless colours (the game spawns the file
with exposure 1), so `color * intensity` is the light's colour in Lantern.

Torches are placed the way the game's generator places them (every third
path tile, then more wherever a tile would be too dim at the low point of its
flicker), and the script checks the same rules: every torch-lit path tile
gets at least twice the safe level, no spot-lit tile gets more than 0.015
from the torches, and the path is a simple walk from start to exit.
"""

import base64
import json
import math
import os
import struct

# The map, far end (exit) at the top as the camera sees it; column 0 on the left.
#   @ start   # floor, lit by torches   S shrine   E exit
#   a-d floor that only the moving spot of that letter reveals
#   . pit     ~ water     ^ spikes
MAP = """
..^^^~~..
..^^^~~..
..~~E~~..
..^^#~~..
..^^#^~..
..^^d^^..
..~~d~^..
..~~d~^..
..^^d~~..
..^^S~~..
..~~#^^..
..~~#^^..
..~##^...
..~#^^...
..^c^^...
..^c~~...
..^c~~...
..~c^~^..
..~c^~^..
..~S~~^..
..~#~~^..
..^#~~~..
..^###~..
..^^~#~..
..^^~#~..
..^^~b~..
...~~b~..
...~~b^..
..~~~b^..
..^^^S^..
..~~^#^..
..~~^#^..
..~###...
..~#^~...
..^a^~...
..^a~~...
..^a~~...
..~a~^...
..~S~^...
..^#^^...
..^#^~~..
..^##~~..
..^~#~~..
..~~#^...
..~~@^^..
..~~^^^..
"""

RIGS = {"a": "chain", "b": "lighthouse", "c": "guard", "d": "chain"}

SAFE_LEVEL = 0.12
LIT_MARGIN = 2.0
MAX_SPILL = 0.015
FLICKER = 0.2
SWAY = 0.06
TORCH = dict(height=1.3, offset=0.55, range=3.0, color=(1.0, 0.55, 0.2), intensity=1.8)
POST = dict(height=0.7, offset=0.5, range=1.25, color=(0.7, 0.42, 0.17), intensity=1.0)
SHRINE_LIGHT = dict(height=1.1, range=1.4, color=(0.35, 0.6, 1.0), intensity=1.2)
EXIT_LIGHT = dict(height=1.8, range=2.6, color=(0.4, 1.0, 0.55), intensity=2.0)
LIGHTHOUSE = dict(color=(0.95, 0.95, 1.0), intensity=17.0, inner=0.14, outer=0.3, range=10.0)
GUARD = dict(color=(1.0, 0.85, 0.55), intensity=3.6, inner=0.2, outer=0.42, range=4.5)
CHAIN = dict(color=(1.0, 0.75, 0.4), intensity=2.6, inner=0.2, outer=0.4, range=4.5)
HAZARDS = {".": "pit", "~": "water", "^": "spikes"}
DIRS = [(1, 0), (-1, 0), (0, 1), (0, -1)]


def parse_map():
    rows = [r for r in MAP.strip().splitlines()][::-1]
    grid = {}
    for row, line in enumerate(rows):
        for col, ch in enumerate(line):
            grid[(col, row)] = ch
    return grid, len(rows[0]), len(rows)


def safe(ch):
    return ch not in HAZARDS


def walk(grid):
    """The path from start to exit; fails unless it is a simple walk."""
    start = next(t for t, c in grid.items() if c == "@")
    path, prev = [start], None
    while grid[path[-1]] != "E":
        here = path[-1]
        nexts = [
            (here[0] + dx, here[1] + dy)
            for dx, dy in DIRS
            if safe(grid.get((here[0] + dx, here[1] + dy), ".")) and (here[0] + dx, here[1] + dy) != prev
        ]
        assert len(nexts) == 1, f"the path forks or ends at {here}: {nexts}"
        prev = here
        path.append(nexts[0])
    assert len(path) == sum(1 for c in grid.values() if safe(c)), "safe tiles off the path"
    return path


def center(t):
    return (t[0] * 1.0, 0.0, -t[1] * 1.0)


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def scale(a, s):
    return tuple(x * s for x in a)


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    length = math.sqrt(dot(a, a))
    return scale(a, 1.0 / length)


def luminance(c):
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]


def point_level(pos, color, rng, p):
    """Light level on the floor (normal +Y) at p: Lantern's point light attenuation."""
    to = sub(pos, p)
    d2 = dot(to, to)
    d = math.sqrt(d2)
    window = min(max(1.0 - (d / rng) ** 4, 0.0), 1.0)
    ndl = max(to[1] / d, 0.0) if d > 1e-12 else 1.0
    return window / max(d2, 1e-4) * ndl * luminance(color)


def torch_bounds(torch, p):
    samples = [(0.0, 0.0, 0.0)] + [
        (math.cos(k / 12 * math.tau) * SWAY, 0.0, math.sin(k / 12 * math.tau) * SWAY) for k in range(12)
    ]
    levels = [point_level(add(torch["pos"], o), torch["color"], torch["range"], p) for o in samples]
    return min(levels) * (1 - FLICKER), max(levels) * (1 + FLICKER)


def static_bounds(torches, tile):
    lo = hi = 0.0
    for t in torches:
        if t["animated"]:
            a, b = torch_bounds(t, center(tile))
        else:
            a = b = point_level(t["pos"], t["color"], t["range"], center(tile))
        lo, hi = lo + a, hi + b
    return lo, hi


def place_torches(grid, path):
    spot_tiles = [t for t in path if grid[t] in RIGS]
    lit = [t for t in path if grid[t] not in RIGS]
    torches = []
    for t in path:
        if grid[t] == "S":
            c = SHRINE_LIGHT
            torches.append(dict(kind="shrine", pos=add(center(t), (0, c["height"], 0)), animated=False,
                                color=scale(c["color"], c["intensity"]), range=c["range"]))
        if grid[t] == "E":
            c = EXIT_LIGHT
            torches.append(dict(kind="exit", pos=add(center(t), (0, c["height"], 0)), animated=False,
                                color=scale(c["color"], c["intensity"]), range=c["range"]))
    progress = {t: i / (len(path) - 1) for i, t in enumerate(path)}

    def try_torch(t, post, turn):
        spec = POST if post else TORCH
        dim = 1.0 if post else 1.0 - 0.3 * progress[t]
        sides = DIRS[turn % 4:] + DIRS[:turn % 4]
        for dx, dy in sides:
            if safe(grid.get((t[0] + dx, t[1] + dy), ".")):
                continue
            pos = add(center(t), (dx * spec["offset"], spec["height"], -dy * spec["offset"]))
            torch = dict(kind="post" if post else "torch", pos=pos, animated=True,
                         color=scale(spec["color"], spec["intensity"] * dim), range=spec["range"])
            if all(static_bounds(torches, s)[1] + torch_bounds(torch, center(s))[1] <= MAX_SPILL for s in spot_tiles):
                torches.append(torch)
                return True
        return False

    for i, t in enumerate(lit):
        if i % 3 == 0:
            try_torch(t, False, i)
    for i, t in enumerate(lit):
        for post in (False, True):
            if static_bounds(torches, t)[0] >= LIT_MARGIN * SAFE_LEVEL:
                break
            try_torch(t, post, i + 1)
        lo = static_bounds(torches, t)[0]
        assert lo >= LIT_MARGIN * SAFE_LEVEL, f"path tile {t} gets only {lo:.3f}"
    for s in spot_tiles:
        hi = static_bounds(torches, s)[1]
        assert hi <= MAX_SPILL, f"spot tile {s} gets {hi:.3f} from the torches"
    return torches


class Builder:
    """Accumulates meshes, materials, nodes and lights, and the one binary buffer."""

    def __init__(self):
        self.buffer = bytearray()
        self.views, self.accessors, self.meshes, self.materials = [], [], [], []
        self.nodes, self.lights, self.material_index = [], [], {}

    def material(self, name, color, roughness, metallic=0.0):
        if name not in self.material_index:
            self.material_index[name] = len(self.materials)
            self.materials.append({
                "name": name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [*color, 1.0],
                    "roughnessFactor": roughness,
                    "metallicFactor": metallic,
                },
            })
        return self.material_index[name]

    def _view(self, data, target):
        while len(self.buffer) % 4:
            self.buffer.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.buffer), "byteLength": len(data), "target": target})
        self.buffer += data
        return len(self.views) - 1

    def primitive(self, shape, material):
        pos, nrm, idx = shape
        p = self._view(struct.pack(f"<{len(pos) * 3}f", *[c for v in pos for c in v]), 34962)
        n = self._view(struct.pack(f"<{len(nrm) * 3}f", *[c for v in nrm for c in v]), 34962)
        i = self._view(struct.pack(f"<{len(idx)}I", *idx), 34963)
        lo = [min(v[k] for v in pos) for k in range(3)]
        hi = [max(v[k] for v in pos) for k in range(3)]
        base = len(self.accessors)
        self.accessors += [
            {"bufferView": p, "componentType": 5126, "count": len(pos), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": n, "componentType": 5126, "count": len(nrm), "type": "VEC3"},
            {"bufferView": i, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        ]
        return {"attributes": {"POSITION": base, "NORMAL": base + 1}, "indices": base + 2, "material": material}

    def mesh(self, name, parts):
        self.meshes.append({"name": name, "primitives": [self.primitive(s, m) for s, m in parts]})
        return len(self.meshes) - 1

    def light(self, kind, color, intensity, rng, inner=None, outer=None):
        light = {"type": kind, "color": list(color), "intensity": intensity, "range": rng}
        if kind == "spot":
            light["spot"] = {"innerConeAngle": inner, "outerConeAngle": outer}
        self.lights.append(light)
        return len(self.lights) - 1

    def node(self, name, translation=(0, 0, 0), rotation=None, mesh=None, light=None, parent=None):
        n = {"name": name, "translation": list(translation)}
        if rotation is not None:
            n["rotation"] = list(rotation)
        if mesh is not None:
            n["mesh"] = mesh
        if light is not None:
            n["extensions"] = {"KHR_lights_punctual": {"light": light}}
        self.nodes.append(n)
        index = len(self.nodes) - 1
        if parent is not None:
            self.nodes[parent].setdefault("children", []).append(index)
        return index

    def gltf(self):
        children = {c for n in self.nodes for c in n.get("children", [])}
        uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.buffer)).decode()
        return {
            "asset": {"version": "2.0", "generator": "example_game/assets/make_level.py"},
            "extensionsUsed": ["KHR_lights_punctual"],
            "extensions": {"KHR_lights_punctual": {"lights": self.lights}},
            "scene": 0,
            "scenes": [{"name": "crypt", "nodes": [i for i in range(len(self.nodes)) if i not in children]}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": len(self.buffer), "uri": uri}],
        }


def quad(corners, normal, shape):
    pos, nrm, idx = shape
    base = len(pos)
    a, b, c = corners[0], corners[1], corners[2]
    u, v = sub(b, a), sub(c, a)
    face = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    order = [0, 1, 2, 0, 2, 3] if dot(face, normal) >= 0 else [0, 2, 1, 0, 3, 2]
    pos += corners
    nrm += [normal] * 4
    idx += [base + k for k in order]


def cuboid(lo, hi, shape=None):
    shape = shape or ([], [], [])
    c = scale(add(lo, hi), 0.5)
    h = scale(sub(hi, lo), 0.5)
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    for k in range(3):
        for sign in (1, -1):
            n = scale(axes[k], sign)
            u, v = axes[(k + 1) % 3], axes[(k + 2) % 3]
            nh, uh, vh = scale(n, h[k]), scale(u, h[(k + 1) % 3]), scale(v, h[(k + 2) % 3])
            corners = [add(add(add(c, nh), scale(uh, su)), scale(vh, sv)) for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            quad(corners, n, shape)
    return shape


def top(y, half=0.5, shape=None):
    shape = shape or ([], [], [])
    quad([(-half, y, -half), (half, y, -half), (half, y, half), (-half, y, half)], (0, 1, 0), shape)
    return shape


def pyramids(shape=None):
    shape = shape or ([], [], [])
    pos, nrm, idx = shape
    for dx, dz in ((-0.24, -0.24), (0.24, -0.24), (0.24, 0.24), (-0.24, 0.24)):
        b, half, height = (dx, -0.3, dz), 0.13, 0.5
        apex = add(b, (0, height, 0))
        inside = add(b, (0, height * 0.25, 0))
        cs = [add(b, (-half, 0, -half)), add(b, (half, 0, -half)), add(b, (half, 0, half)), add(b, (-half, 0, half))]
        for i in range(4):
            p0, p1 = cs[i], cs[(i + 1) % 4]
            u, v = sub(p1, p0), sub(apex, p0)
            n = norm((u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]))
            if dot(n, sub(p0, inside)) < 0:
                n, p1, p2 = scale(n, -1), apex, p1
            else:
                p2 = apex
            base = len(pos)
            pos += [p0, p1, p2]
            nrm += [n] * 3
            idx += [base, base + 1, base + 2]
    return shape


def quat_from_to(a, b):
    """The shortest rotation taking unit vector a to unit vector b, as [x, y, z, w]."""
    a, b = norm(a), norm(b)
    c = dot(a, b)
    if c < -0.999999:
        return [1.0, 0.0, 0.0, 0.0]
    axis = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    q = [*axis, 1.0 + c]
    length = math.sqrt(sum(x * x for x in q))
    return [x / length for x in q]


def build():
    grid, width, rows = parse_map()
    path = walk(grid)
    torches = place_torches(grid, path)
    b = Builder()
    stone = b.material("stone", (0.42, 0.38, 0.33), 0.8)
    mats = {
        "shrine": b.material("shrine", (0.35, 0.45, 0.6), 0.6),
        "exit": b.material("exit", (0.35, 0.52, 0.38), 0.7),
        "pit": b.material("pit", (0.015, 0.015, 0.015), 1.0),
        "water": b.material("water", (0.03, 0.07, 0.12), 0.45),
        "spikes": b.material("spikes", (0.4, 0.33, 0.3), 0.55, 0.3),
        "bed": b.material("spike bed", (0.12, 0.1, 0.09), 1.0),
        "wood": b.material("wood", (0.3, 0.2, 0.12), 1.0),
        "ember": b.material("ember", (1.0, 0.75, 0.45), 1.0),
        "guard": b.material("guard", (0.2, 0.25, 0.45), 0.7),
        "iron": b.material("iron", (0.3, 0.3, 0.3), 0.6, 0.5),
    }
    slab = cuboid((-0.48, -1.2, -0.48), (0.48, 0.0, 0.48))
    floor_mesh = b.mesh("floor", [(slab, stone)])
    shrine_mesh = b.mesh("shrine", [(slab, stone), (cuboid((-0.16, 0, -0.16), (0.16, 0.45, 0.16)), mats["shrine"])])
    gate = cuboid((-0.46, 0, -0.05), (-0.36, 1.7, 0.05))
    cuboid((0.36, 0, -0.05), (0.46, 1.7, 0.05), gate)
    cuboid((-0.56, 1.7, -0.07), (0.56, 1.86, 0.07), gate)
    exit_mesh = b.mesh("exit", [(slab, mats["exit"]), (gate, stone)])
    hazard_mesh = {
        "pit": b.mesh("pit", [(top(-1.4), mats["pit"])]),
        "water": b.mesh("water", [(top(-0.22), mats["water"])]),
        "spikes": b.mesh("spikes", [(top(-0.3), mats["bed"]), (pyramids(), mats["spikes"])]),
    }
    counters = {}

    def tile_name(kind):
        counters[kind] = counters.get(kind, 0) + 1
        return f"{kind}_{counters[kind] - 1}"

    b.node("level difficulty=3")
    for row in range(rows):
        for col in range(width):
            ch, t = grid[(col, row)], (col, row)
            if ch == "@":
                b.node("start", center(t), mesh=floor_mesh)
            elif ch == "E":
                b.node("exit", center(t), mesh=exit_mesh)
            elif ch == "S":
                b.node(tile_name("shrine"), center(t), mesh=shrine_mesh)
            elif ch in HAZARDS:
                kind = HAZARDS[ch]
                b.node(tile_name(f"hazard_{kind}"), center(t), mesh=hazard_mesh[kind])
            else:
                b.node(tile_name("floor"), center(t), mesh=floor_mesh)

    bowl_mesh = b.mesh("bowl", [(cuboid((-0.08, -0.16, -0.08), (0.08, -0.1, 0.08)), mats["ember"])])
    poles = {}
    for i, t in enumerate(torches):
        light = b.light("point", norm_color(t["color"]), max(t["color"]), t["range"])
        if not t["animated"]:
            b.node(f"{t['kind']}_light_{i}", t["pos"], light=light)
            continue
        y = round(t["pos"][1], 4)
        if y not in poles:
            poles[y] = b.mesh(f"pole_{len(poles)}", [(cuboid((-0.04, -0.4, -0.04), (0.04, y - 0.16, 0.04)), mats["wood"])])
        b.node(f"pole_{i}", (t["pos"][0], 0.0, t["pos"][2]), mesh=poles[y])
        b.node(f"torch_{i}", t["pos"], mesh=bowl_mesh, light=light)

    for letter, kind in sorted(RIGS.items()):
        tiles = [t for t in path if grid[t] == letter]
        rig(b, kind, letter, tiles, mats, stone)
    return b.gltf()


def norm_color(c):
    m = max(c)
    return [x / m for x in c]


def spot_light(b, spec):
    return b.light("spot", spec["color"], spec["intensity"], spec["range"], spec["inner"], spec["outer"])


def rig(b, kind, letter, tiles, mats, stone):
    first, last = center(tiles[0]), center(tiles[-1])
    mid = scale(add(first, last), 0.5)
    side = 1.0 if tiles[0][0] <= 4 else -1.0
    housing = cuboid((-0.08, -0.08, 0.03), (0.08, 0.08, 0.18))
    if kind == "lighthouse":
        height, reach = 3.2, 3.5
        base = add(mid, (side * 3.5, 0, 0))
        b.node(f"tower_{letter}", base, mesh=b.mesh(f"tower_{letter}", [(cuboid((-0.32, -0.5, -0.32), (0.32, height - 0.3, 0.32)), stone)]))
        speed = -side * math.tau / 6.0
        # Facing the path at t = 0 (the head's local -Z points at the path when yaw = side * pi/2).
        yaw = side * math.pi / 2 + 1.0
        head = b.node(f"lighthouse_{letter} speed={speed:.4f}", add(base, (0, height, 0)),
                      rotation=[0, math.sin(yaw / 2), 0, math.cos(yaw / 2)],
                      mesh=b.mesh(f"head_{letter}", [(cuboid((-0.26,) * 3, (0.26,) * 3), stone)]))
        lamp_rot = quat_from_to((0, 0, -1), (0, -height, -reach))
        b.node(f"beam_{letter}", rotation=lamp_rot, light=spot_light(b, LIGHTHOUSE), parent=head)
    elif kind == "guard":
        x = (side * 1.6, 0, 0)
        start, end = add(add(first, x), (0, 0, 0.6)), add(add(last, x), (0, 0, -0.6))
        lo = [min(start[k], end[k]) for k in range(3)]
        hi = [max(start[k], end[k]) for k in range(3)]
        walkway = cuboid((lo[0] - 0.22, -1.2, lo[2] - 0.3), (hi[0] + 0.22, 0.02, hi[2] + 0.3))
        b.node(f"walkway_{letter}", mesh=b.mesh(f"walkway_{letter}", [(walkway, stone)]))
        body = cuboid((-0.2, 0.02, -0.15), (0.2, 0.95, 0.15))
        cuboid((-0.13, 0.97, -0.13), (0.13, 1.22, 0.13), body)
        guard = b.node(f"guard_{letter} speed=1.3", start, mesh=b.mesh(f"guard_{letter}", [(body, mats["guard"])]))
        b.node(f"guard_{letter}_end", end)
        hand = (0, 1.35, 0)
        aim = sub(scale(x, -1), hand)
        lamp = b.node(f"lamp_{letter}", hand, rotation=quat_from_to((0, 0, -1), aim), light=spot_light(b, GUARD),
                      parent=guard)
        b.node(f"housing_{letter}", mesh=b.mesh(f"housing_{letter}", [(housing, mats["ember"])]), parent=lamp)
    else:
        height, length = 3.4, 1.6
        anchor = add(mid, (0, height, 0))
        gantry = cuboid((-1.36, 0.1, -0.07), (1.36, 0.24, 0.07))
        for px in (-1.3, 1.3):
            cuboid((px - 0.06, -height - 0.5, -0.06), (px + 0.06, 0.1, 0.06), gantry)
        b.node(f"gantry_{letter}", anchor, mesh=b.mesh(f"gantry_{letter}", [(gantry, mats["wood"])]))
        half = (len(tiles) - 1) * 0.5 + 0.35
        amplitude = math.atan(half / height)
        chain = b.node(f"chain_{letter} amplitude={amplitude:.4f} period=3.6 phase=0.7", anchor,
                       mesh=b.mesh(f"chain_{letter}", [(cuboid((-0.025, -length, -0.025), (0.025, 0, 0.025)), mats["iron"])]))
        s = math.sin(-math.pi / 4)
        lamp = b.node(f"lamp_{letter}", (0, -length, 0), rotation=[s, 0, 0, math.cos(-math.pi / 4)],
                      light=spot_light(b, CHAIN), parent=chain)
        b.node(f"housing_{letter}", mesh=b.mesh(f"housing_{letter}", [(housing, mats["ember"])]), parent=lamp)


def main():
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "crypt.gltf")
    doc = build()
    with open(out, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
        f.write("\n")
    lights = len(doc["extensions"]["KHR_lights_punctual"]["lights"])
    print(f"wrote {out}: {len(doc['nodes'])} nodes, {len(doc['meshes'])} meshes, {lights} lights")


if __name__ == "__main__":
    main()

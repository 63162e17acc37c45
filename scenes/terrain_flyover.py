#!/usr/bin/env python3
"""scenes/terrain_flyover.py: writes scenes/terrain_flyover.xml.

    make && python3 scenes/terrain_flyover.py      (rewrites scenes/terrain_flyover.xml)

The scene is an island: meshes/terrain.ply scaled up, a water plane that floods its
valleys, and ~150 MeshInstances of the blob (rocks and bushes) and of the knot
(sculptures) standing on the ground. This script exists because each instance has to sit
on the terrain: it reads the terrain's heightfield from the PLY that `make` generates
(bin/tessera-meshgen terrain), evaluates the very triangles the renderer will intersect,
and rests every object on the lowest ground under its footprint, sunk a little so none
floats on a slope. Placement is a fixed pseudo-random sequence (a 64-bit LCG), so the
output is the same on every run. Python 3 standard library only; the renderer does not
need this file.
"""
import math
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PLY = os.path.join(HERE, "meshes", "terrain.ply")
OUT = os.path.join(HERE, "terrain_flyover.xml")

GRID = 256                   # quads per side of meshes/terrain.ply (TERRAIN_QUADS)
SCALE_XZ = 16.0              # terrain [-1,1]^2 -> [-16,16]^2 world units
SCALE_Y = 24.0               # heights +-0.09 -> about +-2.2 (1.5x vertical exaggeration)
WATER_Y = -0.045 * SCALE_Y   # water level: floods roughly the lowest quarter of the land
SHORE = 0.25                 # nothing is placed lower than this above the water
N_ROCKS = 62
N_BUSHES = 40
N_KNOTS = 34
N_RING = 12                  # knots in a ring round the landmark on the mountain
LANDMARK = (4.6, 8.3)        # world x z of the big knot, near the highest ridge
RING_RADIUS = 2.6
BOULDER = (-5.0, -1.5)      # world x z of the big blob (the instances' base mesh)


def load_heights(path):
    """The terrain's vertex heights, row-major: index k * (GRID + 1) + i for x index i, z
    index k (x = -1 + 2 i / GRID, z = -1 + 2 k / GRID), as tools/meshgen.c writes them."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii")
    nverts = int(header.split("element vertex ")[1].split()[0])
    n = GRID + 1
    if nverts != n * n or "binary_little_endian" not in header:
        sys.exit("%s: not the %dx%d terrain grid this script expects" % (path, n, n))
    xyz = struct.unpack("<%df" % (3 * nverts), data[end:end + 12 * nverts])
    return xyz[1::3]


HEIGHTS = load_heights(PLY)


def ground(x, z):
    """World height of the terrain surface at world (x, z), on the mesh's own triangles:
    each quad (v00, v10, v01, v11) is split along v00-v11 into (v00, v01, v11) and
    (v00, v11, v10)."""
    n = GRID + 1
    gx = (x / SCALE_XZ + 1.0) * GRID / 2.0
    gz = (z / SCALE_XZ + 1.0) * GRID / 2.0
    i = min(GRID - 1, max(0, int(math.floor(gx))))
    k = min(GRID - 1, max(0, int(math.floor(gz))))
    u, w = gx - i, gz - k
    h00, h10 = HEIGHTS[k * n + i], HEIGHTS[k * n + i + 1]
    h01, h11 = HEIGHTS[(k + 1) * n + i], HEIGHTS[(k + 1) * n + i + 1]
    if w >= u:
        h = h00 + w * (h01 - h00) + u * (h11 - h01)
    else:
        h = h00 + u * (h10 - h00) + w * (h11 - h10)
    return h * SCALE_Y


def ground_min(x, z, r):
    """Lowest ground within radius r of (x, z), sampled on two rings and the centre."""
    low = ground(x, z)
    for ring in (0.5 * r, r):
        for a in range(12):
            t = a * math.pi / 6.0
            low = min(low, ground(x + ring * math.cos(t), z + ring * math.sin(t)))
    return low


class Lcg:
    """Knuth's MMIX 64-bit LCG; uniform() uses the top 53 bits."""

    def __init__(self, seed):
        self.s = seed & 0xFFFFFFFFFFFFFFFF

    def uniform(self, lo=0.0, hi=1.0):
        self.s = (self.s * 6364136223846793005 + 1442695040888963407) & 0xFFFFFFFFFFFFFFFF
        return lo + (hi - lo) * (self.s >> 11) / float(1 << 53)


def place(rng, count, radius_of, taken, lim=14.5):
    """`count` spots (x, z, size) on dry land, each at least its radius plus 0.35 from
    every spot in `taken` (which grows)."""
    spots = []
    tries = 0
    while len(spots) < count:
        tries += 1
        if tries > 200000:
            sys.exit("could not place %d objects" % count)
        x, z = rng.uniform(-lim, lim), rng.uniform(-lim, lim)
        size = radius_of(rng)
        if ground_min(x, z, size) < WATER_Y + SHORE:
            continue
        if any(math.hypot(x - tx, z - tz) < size + tr + 0.35 for tx, tz, tr in taken):
            continue
        taken.append((x, z, size))
        spots.append((x, z, size))
    return spots


def f(v):
    return ("%.4f" % v).rstrip("0").rstrip(".") if v != 0 else "0"


def main():
    rng = Lcg(795)
    taken = [(LANDMARK[0], LANDMARK[1], RING_RADIUS + 0.9), (BOULDER[0], BOULDER[1], 1.3)]
    xf = []      # (kind, id, text)
    objs = []    # xml fragments
    next_id = {"s": 4, "r": 3, "t": 3}   # lower ids: the TEMPLATE's own objects

    def add(kind, text):
        i = next_id[kind]
        next_id[kind] += 1
        xf.append((kind, i, text))
        return "%s%d" % (kind, i)

    inst_id = [10]

    def instance(base, material, tokens, note):
        objs.append('        <MeshInstance id="%d" baseMeshId="%d" resetTransform="true">'
                    '<!-- %s -->\n'
                    '            <Material>%d</Material>\n'
                    '            <Transformations>%s</Transformations>\n'
                    '        </MeshInstance>\n' % (inst_id[0], base, note, material,
                                                  " ".join(tokens)))
        inst_id[0] += 1

    # Rocks: flattened, lumpy, grey; the blob's lowest point is y = -1.07.
    for x, z, a in place(rng, N_ROCKS, lambda r: r.uniform(0.22, 0.55), taken):
        b = a * rng.uniform(0.45, 0.7)
        c = a * rng.uniform(0.7, 1.0)
        y = ground_min(x, z, a) + 0.9 * b
        mat = 4 if rng.uniform() < 0.6 else 5
        instance(2, mat, [add("s", "%s %s %s" % (f(a), f(b), f(c))),
                          add("r", "%s 0 1 0" % f(rng.uniform(0, 360))),
                          add("t", "%s %s %s" % (f(x), f(y), f(z)))], "rock")
    # Bushes: rounder, green, sitting a bit deeper.
    for x, z, a in place(rng, N_BUSHES, lambda r: r.uniform(0.25, 0.45), taken):
        b = a * rng.uniform(0.8, 1.0)
        y = ground_min(x, z, a) + 0.75 * b
        mat = 6 if rng.uniform() < 0.5 else 7
        instance(2, mat, [add("s", "%s %s %s" % (f(a), f(b), f(a))),
                          add("r", "%s 0 1 0" % f(rng.uniform(0, 360))),
                          add("t", "%s %s %s" % (f(x), f(y), f(z)))], "bush")
    # Knots: upright sculptures (the knot lies in its xy plane; lowest point y = -0.862).
    for x, z, s in place(rng, N_KNOTS, lambda r: r.uniform(0.3, 0.5), taken):
        y = ground_min(x, z, s) + 0.83 * s
        mat = (8, 9, 10, 11)[int(rng.uniform(0, 4))]
        instance(1, mat, [add("s", "%s %s %s" % (f(s), f(s), f(s))),
                          add("r", "%s 0 1 0" % f(rng.uniform(0, 360))),
                          add("t", "%s %s %s" % (f(x), f(y), f(z)))], "knot")
    # A ring of knots round the landmark, each facing the centre.
    for j in range(N_RING):
        t = 2.0 * math.pi * j / N_RING
        x = LANDMARK[0] + RING_RADIUS * math.cos(t)
        z = LANDMARK[1] + RING_RADIUS * math.sin(t)
        s = 0.42
        y = ground_min(x, z, s) + 0.83 * s
        # the knot's face normal is +z; turn it to point at the centre
        yaw = math.degrees(math.atan2(-math.cos(t), -math.sin(t)))
        instance(1, 8 + j % 4, [add("s", "%s %s %s" % (f(s), f(s), f(s))),
                                add("r", "%s 0 1 0" % f(yaw)),
                                add("t", "%s %s %s" % (f(x), f(y), f(z)))], "ring knot")
    landmark_y = ground_min(LANDMARK[0], LANDMARK[1], 1.6) + 0.83 * 1.6

    boulder_y = ground_min(BOULDER[0], BOULDER[1], 1.2) + 0.9 * 0.75

    names = {"s": "Scaling", "r": "Rotation", "t": "Translation"}
    xf_text = "".join('        <%s id="%d">%s</%s>\n' % (names[k], i, v, names[k])
                      for k, i, v in xf)
    n_inst = inst_id[0] - 10
    text = (TEMPLATE.replace("@N_INSTANCES@", str(n_inst))
            .replace("@WATER_Y@", f(WATER_Y))
            .replace("@LANDMARK@", "%s %s %s" % (f(LANDMARK[0]), f(landmark_y), f(LANDMARK[1])))
            .replace("@BOULDER@", "%s %s %s" % (f(BOULDER[0]), f(boulder_y), f(BOULDER[1])))
            .replace("@TRANSFORMATIONS@\n", xf_text)
            .replace("@INSTANCES@\n", "".join(objs)))
    with open(OUT, "w") as f_out:
        f_out.write(text)
    print("%s: %d instances" % (OUT, n_inst))


TEMPLATE = """<!-- Terrain flyover: an island landscape seen by two cameras (two images).
     meshes/terrain.ply, scaled to 32x32 units with its heights stretched 1.5x, smooth
     shaded, in a reflective water plane that floods its valleys; on the dry land stand
     @N_INSTANCES@ MeshInstances (resetTransform="true", each with its own Scaling, Rotation
     and Translation, several materials): rocks and bushes made from meshes/blob.ply and
     sculptures made from meshes/knot.ply, with a ring of knots round a big terracotta knot
     on the main ridge and a big granite boulder by the lake. Both base meshes are themselves
     visible (the big knot and the boulder); every other blob and knot is an instance.
     Every object rests on the terrain: the placements were computed from the terrain's own
     triangles by scenes/terrain_flyover.py, which wrote this file (edit that script, not
     this file). Images: terrain_overview.png and terrain_closeup.png, 1280x720 each.
     Meshes: made by bin/tessera-meshgen (run `make`). -->
<Scene>
    <MaxRecursionDepth>4</MaxRecursionDepth>
    <BackgroundColor>150 184 222</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <IntersectionTestEpsilon>1e-6</IntersectionTestEpsilon>

    <Cameras>
        <Camera id="1" type="lookAt">
            <Position>-7 13 -22</Position>
            <GazePoint>0 -0.5 3</GazePoint>
            <Up>0 1 0</Up>
            <FovY>40</FovY>
            <NearDistance>1</NearDistance>
            <ImageResolution>1280 720</ImageResolution>
            <ImageName>terrain_overview.png</ImageName>
        </Camera>
        <Camera id="2" type="lookAt">
            <Position>-0.4 6.2 3.2</Position>
            <GazePoint>4.6 2.2 8.3</GazePoint>
            <Up>0 1 0</Up>
            <FovY>40</FovY>
            <NearDistance>1</NearDistance>
            <ImageResolution>1280 720</ImageResolution>
            <ImageName>terrain_closeup.png</ImageName>
        </Camera>
    </Cameras>

    <Lights>
        <AmbientLight>38 38 40</AmbientLight>
        <!-- the sun: far, high, behind the overview camera's left shoulder -->
        <PointLight id="1">
            <Position>-120 180 -90</Position>
            <Intensity>18000000 17500000 16500000</Intensity>
        </PointLight>
        <!-- sky fill from the other side, bluish -->
        <PointLight id="2">
            <Position>120 90 150</Position>
            <Intensity>1800000 2000000 2600000</Intensity>
        </PointLight>
    </Lights>

    <Materials>
        <!-- 1 grass -->
        <Material id="1">
            <AmbientReflectance>0.30 0.36 0.18</AmbientReflectance>
            <DiffuseReflectance>0.36 0.48 0.20</DiffuseReflectance>
            <SpecularReflectance>0.05 0.05 0.05</SpecularReflectance>
            <PhongExponent>10</PhongExponent>
        </Material>
        <!-- 2 water: a weak mirror over blue -->
        <Material id="2" type="mirror">
            <AmbientReflectance>0.20 0.35 0.55</AmbientReflectance>
            <DiffuseReflectance>0.12 0.26 0.42</DiffuseReflectance>
            <SpecularReflectance>0.6 0.6 0.6</SpecularReflectance>
            <PhongExponent>200</PhongExponent>
            <MirrorReflectance>0.35 0.38 0.42</MirrorReflectance>
        </Material>
        <!-- 3 terracotta for the landmark knot -->
        <Material id="3">
            <AmbientReflectance>0.50 0.25 0.15</AmbientReflectance>
            <DiffuseReflectance>0.72 0.36 0.20</DiffuseReflectance>
            <SpecularReflectance>0.35 0.35 0.35</SpecularReflectance>
            <PhongExponent>40</PhongExponent>
        </Material>
        <!-- 4 grey rock -->
        <Material id="4">
            <AmbientReflectance>0.40 0.40 0.38</AmbientReflectance>
            <DiffuseReflectance>0.50 0.49 0.46</DiffuseReflectance>
            <SpecularReflectance>0.15 0.15 0.15</SpecularReflectance>
            <PhongExponent>20</PhongExponent>
        </Material>
        <!-- 5 sandstone -->
        <Material id="5">
            <AmbientReflectance>0.45 0.35 0.25</AmbientReflectance>
            <DiffuseReflectance>0.60 0.46 0.32</DiffuseReflectance>
            <SpecularReflectance>0.10 0.10 0.10</SpecularReflectance>
            <PhongExponent>15</PhongExponent>
        </Material>
        <!-- 6 dark green bush -->
        <Material id="6">
            <AmbientReflectance>0.12 0.28 0.10</AmbientReflectance>
            <DiffuseReflectance>0.12 0.32 0.10</DiffuseReflectance>
            <SpecularReflectance>0.08 0.08 0.08</SpecularReflectance>
            <PhongExponent>8</PhongExponent>
        </Material>
        <!-- 7 olive bush -->
        <Material id="7">
            <AmbientReflectance>0.28 0.30 0.10</AmbientReflectance>
            <DiffuseReflectance>0.34 0.38 0.12</DiffuseReflectance>
            <SpecularReflectance>0.08 0.08 0.08</SpecularReflectance>
            <PhongExponent>8</PhongExponent>
        </Material>
        <!-- 8 gold -->
        <Material id="8" type="conductor">
            <AmbientReflectance>0.20 0.16 0.06</AmbientReflectance>
            <DiffuseReflectance>0.25 0.20 0.06</DiffuseReflectance>
            <SpecularReflectance>0.7 0.6 0.4</SpecularReflectance>
            <PhongExponent>100</PhongExponent>
            <MirrorReflectance>1.0 0.78 0.34</MirrorReflectance>
            <RefractionIndex>0.37</RefractionIndex>
            <AbsorptionIndex>2.82</AbsorptionIndex>
        </Material>
        <!-- 9 copper -->
        <Material id="9" type="conductor">
            <AmbientReflectance>0.20 0.12 0.08</AmbientReflectance>
            <DiffuseReflectance>0.25 0.13 0.08</DiffuseReflectance>
            <SpecularReflectance>0.7 0.5 0.4</SpecularReflectance>
            <PhongExponent>100</PhongExponent>
            <MirrorReflectance>0.95 0.64 0.54</MirrorReflectance>
            <RefractionIndex>0.27</RefractionIndex>
            <AbsorptionIndex>3.4</AbsorptionIndex>
        </Material>
        <!-- 10 white porcelain -->
        <Material id="10">
            <AmbientReflectance>0.55 0.55 0.55</AmbientReflectance>
            <DiffuseReflectance>0.75 0.75 0.73</DiffuseReflectance>
            <SpecularReflectance>0.6 0.6 0.6</SpecularReflectance>
            <PhongExponent>80</PhongExponent>
        </Material>
        <!-- 11 red lacquer -->
        <Material id="11">
            <AmbientReflectance>0.45 0.08 0.06</AmbientReflectance>
            <DiffuseReflectance>0.70 0.10 0.08</DiffuseReflectance>
            <SpecularReflectance>0.6 0.6 0.6</SpecularReflectance>
            <PhongExponent>80</PhongExponent>
        </Material>
        <!-- 12 mossy granite (the boulder) -->
        <Material id="12">
            <AmbientReflectance>0.34 0.36 0.30</AmbientReflectance>
            <DiffuseReflectance>0.42 0.45 0.36</DiffuseReflectance>
            <SpecularReflectance>0.15 0.15 0.15</SpecularReflectance>
            <PhongExponent>20</PhongExponent>
        </Material>
    </Materials>

    <Transformations>
        <!-- terrain -->
        <Scaling id="1">16 24 16</Scaling>
        <!-- landmark knot on the ridge -->
        <Scaling id="2">1.6 1.6 1.6</Scaling>
        <Rotation id="1">30 0 1 0</Rotation>
        <Translation id="1">@LANDMARK@</Translation>
        <!-- boulder by the lake -->
        <Scaling id="3">1.1 0.75 1.0</Scaling>
        <Rotation id="2">20 0 1 0</Rotation>
        <Translation id="2">@BOULDER@</Translation>
        <!-- the instances, generated -->
@TRANSFORMATIONS@
    </Transformations>

    <VertexData>
        0 @WATER_Y@ 0
    </VertexData>

    <Objects>
        <Mesh id="3" shadingMode="smooth">
            <Material>1</Material>
            <Transformations>s1</Transformations>
            <Faces plyFile="meshes/terrain.ply"/>
        </Mesh>
        <Plane id="1">
            <Material>2</Material>
            <Point>1</Point>
            <Normal>0 1 0</Normal>
        </Plane>
        <!-- the base meshes of every instance, themselves visible -->
        <Mesh id="1" shadingMode="smooth">
            <Material>3</Material>
            <Transformations>s2 r1 t1</Transformations>
            <Faces plyFile="meshes/knot.ply"/>
        </Mesh>
        <Mesh id="2" shadingMode="smooth">
            <Material>12</Material>
            <Transformations>s3 r2 t2</Transformations>
            <Faces plyFile="meshes/blob.ply"/>
        </Mesh>
@INSTANCES@
    </Objects>
</Scene>
"""

if __name__ == "__main__":
    main()

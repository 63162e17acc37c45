<!-- Tessera showcase: the project's default scene (README quick start).

     One image, 1280x720, of a small stage on an infinite floor plane between a back wall
     and a wall behind the camera (so that reflections see something), lit by three point
     lights and an ambient term, MaxRecursionDepth 6. It shows every feature of the format:

       * every material type: plain Blinn-Phong (red ellipsoid, plaster blobs, the coloured
         knot tower), mirror (sphere, far left), conductor with RefractionIndex,
         AbsorptionIndex and MirrorReflectance (copper knot, gold knot), and dielectric with
         RefractionIndex and a Beer's-law AbsorptionCoefficient (the teal glass sphere,
         front centre, which shows the tower refracted upside down);
       * flat and smooth shading on the same PLY: the two plaster blobs at the back
         (left flat, right smooth);
       * instancing: the gold knot is a MeshInstance of the copper knot with
         resetTransform="false" and a negative scaling, so it is the copper knot's mirror
         image (a trefoil of the other handedness) across the x = 0 plane; the five-knot
         tower is a chain of instances: its foot is a resetTransform="true" instance of the
         copper knot, laid flat, with its own material, and each link above is based on the
         one below and adds the same Composite matrix, a 36 degree turn about the tower's
         axis plus a lift;
       * transformations: Translation, Scaling, Rotation and Composite, including an
         ellipsoid (a unit sphere under non-uniform scaling, then rotated and moved);
       * Plane objects (floor and walls), Spheres, PLY Meshes and MeshInstances.

     Meshes: meshes/knot.ply and meshes/blob.ply, made by bin/tessera-meshgen (run `make`). -->
<Scene>
    <MaxRecursionDepth>6</MaxRecursionDepth>
    <BackgroundColor>18 24 38</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <IntersectionTestEpsilon>1e-6</IntersectionTestEpsilon>

    <Cameras>
        <Camera id="1">
            <Position>0 4.6 11.5</Position>
            <Gaze>0 -0.30 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-0.46 0.46 -0.25875 0.25875</NearPlane>
            <NearDistance>1</NearDistance>
            <ImageResolution>1280 720</ImageResolution>
            <ImageName>showcase.png</ImageName>
        </Camera>
    </Cameras>

    <Lights>
        <AmbientLight>25 25 25</AmbientLight>
        <!-- key: high, front left -->
        <PointLight id="1">
            <Position>-6 9 8</Position>
            <Intensity>30000 29000 27000</Intensity>
        </PointLight>
        <!-- fill: low, front right, cooler -->
        <PointLight id="2">
            <Position>7 4 5</Position>
            <Intensity>6000 6600 7600</Intensity>
        </PointLight>
        <!-- rim: behind the stage -->
        <PointLight id="3">
            <Position>2 8 -5</Position>
            <Intensity>6000 6000 6000</Intensity>
        </PointLight>
    </Lights>

    <Materials>
        <!-- 1 floor: matte warm grey -->
        <Material id="1">
            <AmbientReflectance>0.35 0.33 0.30</AmbientReflectance>
            <DiffuseReflectance>0.42 0.40 0.37</DiffuseReflectance>
            <SpecularReflectance>0.10 0.10 0.10</SpecularReflectance>
            <PhongExponent>8</PhongExponent>
        </Material>
        <!-- 2 copper conductor -->
        <Material id="2" type="conductor">
            <AmbientReflectance>0.10 0.06 0.04</AmbientReflectance>
            <DiffuseReflectance>0.12 0.06 0.04</DiffuseReflectance>
            <SpecularReflectance>0.6 0.45 0.35</SpecularReflectance>
            <PhongExponent>120</PhongExponent>
            <MirrorReflectance>0.95 0.64 0.54</MirrorReflectance>
            <RefractionIndex>0.27</RefractionIndex>
            <AbsorptionIndex>3.4</AbsorptionIndex>
        </Material>
        <!-- 3 gold conductor -->
        <Material id="3" type="conductor">
            <AmbientReflectance>0.10 0.08 0.03</AmbientReflectance>
            <DiffuseReflectance>0.12 0.09 0.03</DiffuseReflectance>
            <SpecularReflectance>0.6 0.5 0.3</SpecularReflectance>
            <PhongExponent>120</PhongExponent>
            <MirrorReflectance>1.0 0.78 0.34</MirrorReflectance>
            <RefractionIndex>0.37</RefractionIndex>
            <AbsorptionIndex>2.82</AbsorptionIndex>
        </Material>
        <!-- 4 teal glass: Beer's law absorbs red most, so thick parts go deep teal -->
        <Material id="4" type="dielectric">
            <AmbientReflectance>0 0 0</AmbientReflectance>
            <DiffuseReflectance>0 0 0</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
            <AbsorptionCoefficient>0.9 0.15 0.25</AbsorptionCoefficient>
            <RefractionIndex>1.5</RefractionIndex>
        </Material>
        <!-- 5 mirror -->
        <Material id="5" type="mirror">
            <AmbientReflectance>0.02 0.02 0.02</AmbientReflectance>
            <DiffuseReflectance>0.03 0.03 0.03</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>300</PhongExponent>
            <MirrorReflectance>0.9 0.9 0.9</MirrorReflectance>
        </Material>
        <!-- 6 red plastic -->
        <Material id="6">
            <AmbientReflectance>0.40 0.06 0.05</AmbientReflectance>
            <DiffuseReflectance>0.75 0.10 0.08</DiffuseReflectance>
            <SpecularReflectance>0.6 0.6 0.6</SpecularReflectance>
            <PhongExponent>60</PhongExponent>
        </Material>
        <!-- 7 plaster -->
        <Material id="7">
            <AmbientReflectance>0.45 0.44 0.42</AmbientReflectance>
            <DiffuseReflectance>0.70 0.68 0.64</DiffuseReflectance>
            <SpecularReflectance>0.35 0.35 0.35</SpecularReflectance>
            <PhongExponent>40</PhongExponent>
        </Material>
        <!-- 8..12 the knot tower, bottom to top -->
        <Material id="8">
            <AmbientReflectance>0.35 0.10 0.30</AmbientReflectance>
            <DiffuseReflectance>0.60 0.15 0.55</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <Material id="9">
            <AmbientReflectance>0.15 0.15 0.40</AmbientReflectance>
            <DiffuseReflectance>0.20 0.25 0.75</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <Material id="10">
            <AmbientReflectance>0.10 0.35 0.35</AmbientReflectance>
            <DiffuseReflectance>0.10 0.60 0.60</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <Material id="11">
            <AmbientReflectance>0.15 0.40 0.10</AmbientReflectance>
            <DiffuseReflectance>0.25 0.70 0.15</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <Material id="12">
            <AmbientReflectance>0.45 0.35 0.05</AmbientReflectance>
            <DiffuseReflectance>0.85 0.65 0.10</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <!-- 13 walls: pale blue-grey -->
        <Material id="13">
            <AmbientReflectance>0.30 0.32 0.36</AmbientReflectance>
            <DiffuseReflectance>0.40 0.44 0.50</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
    </Materials>

    <Transformations>
        <!-- copper knot: standing, turned toward the centre, left of it -->
        <Scaling id="1">0.9 0.9 0.9</Scaling>
        <Rotation id="1">28 0 1 0</Rotation>
        <Translation id="1">-2.3 0.8 0.9</Translation>
        <!-- the mirror across x = 0 -->
        <Scaling id="2">-1 1 1</Scaling>
        <!-- glass sphere, front centre -->
        <Translation id="2">0 0.85 2.2</Translation>
        <!-- mirror sphere and ellipsoid (unit sphere at the origin) -->
        <Translation id="3">-4.1 1 -0.7</Translation>
        <Scaling id="3">1.25 0.55 0.75</Scaling>
        <Rotation id="2">-35 0 1 0</Rotation>
        <Translation id="4">4.1 0.55 -0.5</Translation>
        <!-- plaster blobs at the back -->
        <Scaling id="4">0.95 0.95 0.95</Scaling>
        <Translation id="5">-1.9 1.02 -2.6</Translation>
        <Translation id="6">1.9 1.02 -2.6</Translation>
        <!-- tower: a knot laid flat at the foot, then each link turns 36 degrees about the
             vertical axis through (0, 0, -3.3) and rises 0.36:
             C = T(0, 0.36, 0) T(0, 0, -3.3) Ry(36) T(0, 0, 3.3) -->
        <Scaling id="5">0.6 0.6 0.6</Scaling>
        <Rotation id="3">90 1 0 0</Rotation>
        <Translation id="7">0 0.26 -3.3</Translation>
        <Composite id="1">
            0.809017 0 0.587785 1.939691
            0 1 0 0.36
            -0.587785 0 0.809017 -0.630244
            0 0 0 1
        </Composite>
    </Transformations>

    <VertexData>
        0 0 0
        0 0 -7
        0 0 16
    </VertexData>

    <Objects>
        <Plane id="1">
            <Material>1</Material>
            <Point>1</Point>
            <Normal>0 1 0</Normal>
        </Plane>
        <!-- back wall, and a wall behind the camera for the reflections to see -->
        <Plane id="2">
            <Material>13</Material>
            <Point>2</Point>
            <Normal>0 0 1</Normal>
        </Plane>
        <Plane id="3">
            <Material>13</Material>
            <Point>3</Point>
            <Normal>0 0 -1</Normal>
        </Plane>

        <!-- copper knot, and its mirror image in gold -->
        <Mesh id="2" shadingMode="smooth">
            <Material>2</Material>
            <Transformations>s1 r1 t1</Transformations>
            <Faces plyFile="meshes/knot.ply"/>
        </Mesh>
        <MeshInstance id="3" baseMeshId="2" resetTransform="false">
            <Material>3</Material>
            <Transformations>s2</Transformations>
        </MeshInstance>

        <!-- the same blob PLY, flat (left) and smooth (right) -->
        <Mesh id="4">
            <Material>7</Material>
            <Transformations>s4 t5</Transformations>
            <Faces plyFile="meshes/blob.ply"/>
        </Mesh>
        <Mesh id="5" shadingMode="smooth">
            <Material>7</Material>
            <Transformations>s4 t6</Transformations>
            <Faces plyFile="meshes/blob.ply"/>
        </Mesh>
        <!-- the knot tower: 6 is the foot (reset from the copper knot), 7..10 chain on it -->
        <MeshInstance id="6" baseMeshId="2" resetTransform="true">
            <Material>8</Material>
            <Transformations>s5 r3 t7</Transformations>
        </MeshInstance>
        <MeshInstance id="7" baseMeshId="6">
            <Material>9</Material>
            <Transformations>c1</Transformations>
        </MeshInstance>
        <MeshInstance id="8" baseMeshId="7">
            <Material>10</Material>
            <Transformations>c1</Transformations>
        </MeshInstance>
        <MeshInstance id="9" baseMeshId="8">
            <Material>11</Material>
            <Transformations>c1</Transformations>
        </MeshInstance>
        <MeshInstance id="10" baseMeshId="9">
            <Material>12</Material>
            <Transformations>c1</Transformations>
        </MeshInstance>

        <Sphere id="1">
            <Material>5</Material>
            <Center>1</Center>
            <Radius>1</Radius>
            <Transformations>t3</Transformations>
        </Sphere>
        <Sphere id="2">
            <Material>6</Material>
            <Center>1</Center>
            <Radius>1</Radius>
            <Transformations>s3 r2 t4</Transformations>
        </Sphere>
        <Sphere id="3">
            <Material>4</Material>
            <Center>1</Center>
            <Radius>0.85</Radius>
            <Transformations>t2</Transformations>
        </Sphere>
    </Objects>
</Scene>

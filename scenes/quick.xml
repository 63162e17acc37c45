<!-- Quick: a 320x240 scene that renders in a blink, for tests and smoke checks. It needs
     no PLY file (everything is inline or analytic), yet touches most of the format: a
     standard camera, two point lights and ambient, a ground quad as an inline Mesh, a flat
     shaded inline pyramid and a MeshInstance of it (resetTransform="false", mirrored by a
     negative scaling) with its own material, a Triangle, a mirror sphere, a glass sphere
     with Beer's-law absorption, a copper ellipsoid (non-uniform Scaling and Rotation) and
     a Composite transformation. MaxRecursionDepth 5. -->
<Scene>
    <MaxRecursionDepth>5</MaxRecursionDepth>
    <BackgroundColor>40 50 70</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>

    <Cameras>
        <Camera id="1">
            <Position>0 2.2 6</Position>
            <Gaze>0 -0.3 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-0.6 0.6 -0.45 0.45</NearPlane>
            <NearDistance>1</NearDistance>
            <ImageResolution>320 240</ImageResolution>
            <ImageName>quick.png</ImageName>
        </Camera>
    </Cameras>

    <Lights>
        <AmbientLight>30 30 30</AmbientLight>
        <PointLight id="1">
            <Position>-4 6 5</Position>
            <Intensity>14000 13500 12500</Intensity>
        </PointLight>
        <PointLight id="2">
            <Position>5 3 2</Position>
            <Intensity>3000 3300 3800</Intensity>
        </PointLight>
    </Lights>

    <Materials>
        <!-- 1 ground -->
        <Material id="1">
            <AmbientReflectance>0.4 0.4 0.4</AmbientReflectance>
            <DiffuseReflectance>0.55 0.55 0.5</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
        <!-- 2 blue plastic -->
        <Material id="2">
            <AmbientReflectance>0.15 0.2 0.5</AmbientReflectance>
            <DiffuseReflectance>0.2 0.3 0.8</DiffuseReflectance>
            <SpecularReflectance>0.6 0.6 0.6</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <!-- 3 orange plastic -->
        <Material id="3">
            <AmbientReflectance>0.5 0.25 0.05</AmbientReflectance>
            <DiffuseReflectance>0.85 0.45 0.1</DiffuseReflectance>
            <SpecularReflectance>0.6 0.6 0.6</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <!-- 4 mirror -->
        <Material id="4" type="mirror">
            <AmbientReflectance>0 0 0</AmbientReflectance>
            <DiffuseReflectance>0.05 0.05 0.05</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
            <MirrorReflectance>0.85 0.85 0.85</MirrorReflectance>
        </Material>
        <!-- 5 green glass -->
        <Material id="5" type="dielectric">
            <AmbientReflectance>0 0 0</AmbientReflectance>
            <DiffuseReflectance>0 0 0</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
            <RefractionIndex>1.5</RefractionIndex>
            <AbsorptionCoefficient>0.6 0.1 0.5</AbsorptionCoefficient>
        </Material>
        <!-- 6 copper -->
        <Material id="6" type="conductor">
            <AmbientReflectance>0.1 0.06 0.04</AmbientReflectance>
            <DiffuseReflectance>0.12 0.06 0.04</DiffuseReflectance>
            <SpecularReflectance>0.6 0.45 0.35</SpecularReflectance>
            <PhongExponent>100</PhongExponent>
            <MirrorReflectance>0.95 0.64 0.54</MirrorReflectance>
            <RefractionIndex>0.27</RefractionIndex>
            <AbsorptionIndex>3.4</AbsorptionIndex>
        </Material>
        <!-- 7 magenta plastic -->
        <Material id="7">
            <AmbientReflectance>0.45 0.1 0.35</AmbientReflectance>
            <DiffuseReflectance>0.7 0.15 0.55</DiffuseReflectance>
            <SpecularReflectance>0.4 0.4 0.4</SpecularReflectance>
            <PhongExponent>30</PhongExponent>
        </Material>
    </Materials>

    <Transformations>
        <Translation id="1">-2.0 0 -0.4</Translation>
        <Scaling id="1">-1 1 1</Scaling>
        <Translation id="2">-0.75 0.6 0.9</Translation>
        <Translation id="3">0.85 0.5 1.2</Translation>
        <Scaling id="2">0.8 0.35 0.5</Scaling>
        <Rotation id="1">30 0 1 0</Rotation>
        <Translation id="4">0.1 0.35 -0.9</Translation>
        <!-- lifts the triangle and leans it back: rows of a 4x4, row-major -->
        <Composite id="1">
            1 0 0 0
            0 0.94 0.34 0.05
            0 -0.34 0.94 -2.2
            0 0 0 1
        </Composite>
    </Transformations>

    <VertexData>
        -6 0 -6
         6 0 -6
         6 0  4
        -6 0  4
         0 0 0
        -0.6 0 0.5
         0.6 0 0.5
         0.2 0 -0.6
         0.1 1.3 0.1
        -0.9 0 0
         0.9 0 0
         0 1.5 0
    </VertexData>

    <Objects>
        <Mesh id="1">
            <Material>1</Material>
            <Faces>1 4 3  1 3 2</Faces>
        </Mesh>
        <!-- a three-sided pyramid, flat shaded, left; its mirror image on the right -->
        <Mesh id="2">
            <Material>2</Material>
            <Transformations>t1</Transformations>
            <Faces>6 7 9  7 8 9  8 6 9</Faces>
        </Mesh>
        <MeshInstance id="3" baseMeshId="2" resetTransform="false">
            <Material>3</Material>
            <Transformations>s1</Transformations>
        </MeshInstance>
        <Triangle id="1">
            <Material>7</Material>
            <Indices>10 11 12</Indices>
            <Transformations>c1</Transformations>
        </Triangle>
        <Sphere id="1">
            <Material>4</Material>
            <Center>5</Center>
            <Radius>0.6</Radius>
            <Transformations>t2</Transformations>
        </Sphere>
        <Sphere id="2">
            <Material>5</Material>
            <Center>5</Center>
            <Radius>0.5</Radius>
            <Transformations>t3</Transformations>
        </Sphere>
        <Sphere id="3">
            <Material>6</Material>
            <Center>5</Center>
            <Radius>1</Radius>
            <Transformations>s2 r1 t4</Transformations>
        </Sphere>
    </Objects>
</Scene>

<!-- A small valid scene for tests/e2e_cli.sh and tests/e2e_hostile.sh: 64x48,
     two cameras, spheres (one mirror, one ellipsoid), triangles, an inline
     mesh, a PLY mesh (ok_tetra.ply, written by make_binary_fixtures.sh) and a
     mesh instance. Fast on purpose: it renders in well under a second. -->
<Scene>
    <MaxRecursionDepth>3</MaxRecursionDepth>
    <BackgroundColor>20 30 40</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <IntersectionTestEpsilon>1e-6</IntersectionTestEpsilon>
    <Cameras>
        <Camera id="1">
            <Position>0 0.5 2</Position>
            <Gaze>0 -0.1 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-1 1 -0.75 0.75</NearPlane>
            <NearDistance>1.2</NearDistance>
            <ImageResolution>64 48</ImageResolution>
            <ImageName>ok_front.png</ImageName>
        </Camera>
        <Camera id="2" type="lookAt">
            <Position>3 2 1</Position>
            <GazePoint>0 0 -4</GazePoint>
            <Up>0 1 0</Up>
            <FovY>50</FovY>
            <NearDistance>1</NearDistance>
            <ImageResolution>64 48</ImageResolution>
            <ImageName>ok_side.png</ImageName>
        </Camera>
    </Cameras>
    <Lights>
        <AmbientLight>25 25 25</AmbientLight>
        <PointLight id="1">
            <Position>2 4 0</Position>
            <Intensity>20000 20000 20000</Intensity>
        </PointLight>
        <PointLight id="2">
            <Position>-3 1 -2</Position>
            <Intensity>5000 4000 3000</Intensity>
        </PointLight>
    </Lights>
    <Materials>
        <Material id="1">
            <AmbientReflectance>1 1 1</AmbientReflectance>
            <DiffuseReflectance>0.6 0.6 0.6</DiffuseReflectance>
            <SpecularReflectance>0.3 0.3 0.3</SpecularReflectance>
            <PhongExponent>20</PhongExponent>
        </Material>
        <Material id="2" type="mirror">
            <AmbientReflectance>0.1 0.1 0.1</AmbientReflectance>
            <DiffuseReflectance>0.1 0.1 0.2</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <MirrorReflectance>0.7 0.7 0.7</MirrorReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
        <Material id="3">
            <AmbientReflectance>0.5 0.2 0.2</AmbientReflectance>
            <DiffuseReflectance>0.8 0.2 0.2</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
    </Materials>
    <Transformations>
        <Translation id="1">2 0 0</Translation>
        <Scaling id="1">1 0.5 1</Scaling>
        <Rotation id="1">30 0 1 0</Rotation>
    </Transformations>
    <VertexData>
        -5 -1 2
        5 -1 2
        5 -1 -10
        -5 -1 -10
        -1 0 -4
        1.2 0.3 -5
        -1.5 0 -6
        -0.5 -0.5 -3
    </VertexData>
    <Objects>
        <Mesh id="1">
            <Material>1</Material>
            <Faces>
                1 2 3
                1 3 4
            </Faces>
        </Mesh>
        <Mesh id="2" shadingMode="smooth">
            <Material>3</Material>
            <Transformations>r1</Transformations>
            <Faces plyFile="ok_tetra.ply"/>
        </Mesh>
        <MeshInstance id="3" baseMeshId="2">
            <Material>1</Material>
            <Transformations>s1 t1</Transformations>
        </MeshInstance>
        <Triangle id="1">
            <Material>3</Material>
            <Indices>5 6 7</Indices>
        </Triangle>
        <Sphere id="1">
            <Material>2</Material>
            <Center>5</Center>
            <Radius>0.6</Radius>
        </Sphere>
        <Sphere id="2">
            <Material>1</Material>
            <Center>8</Center>
            <Radius>0.3</Radius>
            <Transformations>s1</Transformations>
        </Sphere>
    </Objects>
</Scene>

<!-- hostile fixture: an ImageName the coordinator keeps for its own files -->
<Scene>
    <MaxRecursionDepth>2</MaxRecursionDepth>
    <BackgroundColor>10 10 10</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <Cameras>
        <Camera id="1">
            <Position>0 0 0</Position>
            <Gaze>0 0 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-1 1 -0.75 0.75</NearPlane>
            <NearDistance>1</NearDistance>
            <ImageResolution>64 48</ImageResolution>
            <ImageName>.tessera-journal</ImageName>
        </Camera>
    </Cameras>
    <Lights>
        <AmbientLight>25 25 25</AmbientLight>
        <PointLight id="1">
            <Position>0 4 0</Position>
            <Intensity>1000 1000 1000</Intensity>
        </PointLight>
    </Lights>
    <Materials>
        <Material id="1">
            <AmbientReflectance>1 1 1</AmbientReflectance>
            <DiffuseReflectance>0.5 0.5 0.5</DiffuseReflectance>
            <SpecularReflectance>0.2 0.2 0.2</SpecularReflectance>
            <PhongExponent>10</PhongExponent>
        </Material>
    </Materials>
    <Transformations>
        <Translation id="1">0.5 0 0</Translation>
        <Scaling id="1">1 1 1</Scaling>
    </Transformations>
    <VertexData>
        -1 -1 -5
        1 -1 -5
        0 1 -5
        0 0 -6
    </VertexData>
    <Objects>
        <Mesh id="1">
            <Material>1</Material>
            <Faces>1 2 3</Faces>
        </Mesh>
        <MeshInstance id="2" baseMeshId="1">
            <Transformations>t1</Transformations>
        </MeshInstance>
        <Triangle id="1">
            <Material>1</Material>
            <Indices>1 2 3</Indices>
        </Triangle>
        <Sphere id="1">
            <Material>1</Material>
            <Center>4</Center>
            <Radius>0.5</Radius>
        </Sphere>
    </Objects>
</Scene>

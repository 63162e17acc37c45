<!-- For tests/e2e_anim.sh: the scene of anim_path.xml with, instead of its <CameraPath>,
     an ordinary lookAt camera holding the values of the path's key at frame 4 (same
     Position, GazePoint, Up, FovY, NearDistance, ImageResolution). Its image,
     anim_path_key4.png, must be byte-identical to the path's anim_path_4.png. -->
<Scene>
    <MaxRecursionDepth>3</MaxRecursionDepth>
    <BackgroundColor>20 30 40</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <Cameras>
        <Camera id="1" type="lookAt">
            <Position>3.7 1.45 2.3</Position>
            <GazePoint>0.1 0.2 -0.3</GazePoint>
            <Up>0.05 1 0</Up>
            <FovY>45</FovY>
            <NearDistance>1</NearDistance>
            <ImageResolution>96 72</ImageResolution>
            <ImageName>anim_path_key4.png</ImageName>
        </Camera>
    </Cameras>
    <Lights>
        <AmbientLight>25 25 25</AmbientLight>
        <PointLight id="1">
            <Position>2 5 3</Position>
            <Intensity>30000 29000 27000</Intensity>
        </PointLight>
        <PointLight id="2">
            <Position>-4 2 -2</Position>
            <Intensity>6000 7000 9000</Intensity>
        </PointLight>
    </Lights>
    <Materials>
        <Material id="1">
            <AmbientReflectance>0.4 0.4 0.4</AmbientReflectance>
            <DiffuseReflectance>0.6 0.6 0.55</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
        <Material id="2" type="mirror">
            <AmbientReflectance>0 0 0</AmbientReflectance>
            <DiffuseReflectance>0.05 0.05 0.05</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
            <MirrorReflectance>0.8 0.8 0.8</MirrorReflectance>
        </Material>
        <Material id="3">
            <AmbientReflectance>0.5 0.2 0.1</AmbientReflectance>
            <DiffuseReflectance>0.85 0.35 0.15</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>40</PhongExponent>
        </Material>
        <Material id="4">
            <AmbientReflectance>0.15 0.2 0.5</AmbientReflectance>
            <DiffuseReflectance>0.2 0.3 0.8</DiffuseReflectance>
            <SpecularReflectance>0.4 0.4 0.4</SpecularReflectance>
            <PhongExponent>20</PhongExponent>
        </Material>
    </Materials>
    <Transformations>
        <Translation id="1">-1.1 0.6 0.3</Translation>
        <Translation id="2">1.0 0.45 -0.4</Translation>
        <Scaling id="1">0.9 0.45 0.6</Scaling>
        <Rotation id="1">35 0 1 0</Rotation>
        <Translation id="3">0.2 0.4 1.3</Translation>
    </Transformations>
    <VertexData>
        -6 0 -6
         6 0 -6
         6 0  6
        -6 0  6
         0 0 0
        -0.5 0 -1.5
         0.6 0 -1.7
         0 1.4 -1.6
    </VertexData>
    <Objects>
        <Mesh id="1">
            <Material>1</Material>
            <Faces>1 4 3  1 3 2</Faces>
        </Mesh>
        <Triangle id="1">
            <Material>4</Material>
            <Indices>6 7 8</Indices>
        </Triangle>
        <Sphere id="1">
            <Material>2</Material>
            <Center>5</Center>
            <Radius>0.6</Radius>
            <Transformations>t1</Transformations>
        </Sphere>
        <Sphere id="2">
            <Material>3</Material>
            <Center>5</Center>
            <Radius>1</Radius>
            <Transformations>s1 r1 t2</Transformations>
        </Sphere>
        <Sphere id="3">
            <Material>4</Material>
            <Center>5</Center>
            <Radius>0.35</Radius>
            <Transformations>t3</Transformations>
        </Sphere>
    </Objects>
</Scene>

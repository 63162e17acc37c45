<!-- scenes/orbit.xml: a camera animation written compactly with the project's
     <CameraPath> extension (docs/CAMERA-PATH.md): 48 frames of a camera circling a
     glass knot and a copper blob, from four keyframes with Catmull-Rom interpolation.
     Renders orbit_0000.png ... orbit_0047.png (320x240 each); add
     "video orbit.mp4" (as an option) to get a video. -->
<Scene>
    <BackgroundColor>30 34 48</BackgroundColor>
    <MaxRecursionDepth>4</MaxRecursionDepth>
    <Cameras>
        <CameraPath id="1" frames="48" interpolation="catmull-rom">
            <FovY>40</FovY>
            <NearDistance>1</NearDistance>
            <ImageResolution>320 240</ImageResolution>
            <ImageName>orbit_%04d.png</ImageName>
            <Key frame="0"><Position>0 1.2 4</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up></Key>
            <Key frame="12"><Position>4 1.6 0</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up></Key>
            <Key frame="24"><Position>0 2.0 -4</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up></Key>
            <Key frame="36"><Position>-4 1.6 0</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up></Key>
            <Key frame="47"><Position>-0.5 1.25 3.97</Position><GazePoint>0 0 0</GazePoint><Up>0 1 0</Up></Key>
        </CameraPath>
    </Cameras>
    <Lights>
        <AmbientLight>25 25 25</AmbientLight>
        <PointLight id="1"><Position>3 6 4</Position><Intensity>60000 58000 52000</Intensity></PointLight>
        <PointLight id="2"><Position>-4 3 -3</Position><Intensity>20000 22000 30000</Intensity></PointLight>
    </Lights>
    <Materials>
        <Material id="1"><AmbientReflectance>0.3 0.3 0.3</AmbientReflectance><DiffuseReflectance>0.55 0.55 0.5</DiffuseReflectance><SpecularReflectance>0.1 0.1 0.1</SpecularReflectance><PhongExponent>10</PhongExponent></Material>
        <Material id="2" type="dielectric"><AmbientReflectance>0 0 0</AmbientReflectance><DiffuseReflectance>0 0 0</DiffuseReflectance><SpecularReflectance>0 0 0</SpecularReflectance><RefractionIndex>1.5</RefractionIndex><AbsorptionCoefficient>0.3 0.08 0.05</AbsorptionCoefficient></Material>
        <Material id="3" type="conductor"><AmbientReflectance>0 0 0</AmbientReflectance><DiffuseReflectance>0.1 0.05 0.03</DiffuseReflectance><SpecularReflectance>0.5 0.4 0.3</SpecularReflectance><PhongExponent>80</PhongExponent><MirrorReflectance>0.95 0.64 0.54</MirrorReflectance><RefractionIndex>0.27</RefractionIndex><AbsorptionIndex>3.41</AbsorptionIndex></Material>
    </Materials>
    <Transformations>
        <Translation id="1">0 -0.9 0</Translation>
        <Scaling id="1">5 1 5</Scaling>
        <Translation id="2">0.9 -0.4 0.6</Translation>
        <Scaling id="2">0.5 0.5 0.5</Scaling>
        <Rotation id="1">30 1 0 0</Rotation>
    </Transformations>
    <VertexData>-1 0 -1  1 0 -1  1 0 1  -1 0 1</VertexData>
    <Objects>
        <Mesh id="1"><Material>1</Material><Transformations>s1 t1</Transformations><Faces>1 3 2 1 4 3</Faces></Mesh>
        <Mesh id="2" shadingMode="smooth"><Material>2</Material><Transformations>r1</Transformations><Faces plyFile="meshes/knot.ply"/></Mesh>
        <Mesh id="3" shadingMode="smooth"><Material>3</Material><Transformations>s2 t2</Transformations><Faces plyFile="meshes/blob.ply"/></Mesh>
    </Objects>
</Scene>

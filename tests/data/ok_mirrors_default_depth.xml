<!-- Two facing mirror planes and a red sphere between them, with no MaxRecursionDepth:
     the sphere's reflections of reflections show only when the default depth is more
     than 1. tests/e2e_json.sh renders it as it is, in JSON, and with the element set to
     6 (the default: the same bytes) and to 1 (different bytes). -->
<Scene>
    <BackgroundColor>10 10 30</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <Cameras>
        <Camera id="1">
            <Position>0 0.5 6</Position>
            <Gaze>0.35 -0.05 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-1 1 -0.75 0.75</NearPlane>
            <NearDistance>1.2</NearDistance>
            <ImageResolution>160 120</ImageResolution>
            <ImageName>mirrors_default_depth.png</ImageName>
        </Camera>
    </Cameras>
    <Lights>
        <AmbientLight>20 20 20</AmbientLight>
        <PointLight id="1">
            <Position>0 4 4</Position>
            <Intensity>3000 3000 3000</Intensity>
        </PointLight>
    </Lights>
    <Materials>
        <Material id="1">
            <AmbientReflectance>1 0.2 0.2</AmbientReflectance>
            <DiffuseReflectance>0.9 0.1 0.1</DiffuseReflectance>
            <SpecularReflectance>0.5 0.5 0.5</SpecularReflectance>
            <PhongExponent>40</PhongExponent>
        </Material>
        <Material id="2" type="mirror">
            <AmbientReflectance>0 0 0</AmbientReflectance>
            <DiffuseReflectance>0.05 0.05 0.05</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
            <MirrorReflectance>0.9 0.9 0.9</MirrorReflectance>
        </Material>
        <Material id="3">
            <AmbientReflectance>0.5 0.5 0.5</AmbientReflectance>
            <DiffuseReflectance>0.5 0.5 0.5</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
    </Materials>
    <VertexData>
        0 0 0
        -2.5 0 0
        2.5 0 0
        0 -1 0
    </VertexData>
    <Objects>
        <Sphere id="1">
            <Material>1</Material>
            <Center>1</Center>
            <Radius>0.8</Radius>
        </Sphere>
        <Plane id="1">
            <Material>2</Material>
            <Point>2</Point>
            <Normal>1 0 0</Normal>
        </Plane>
        <Plane id="2">
            <Material>2</Material>
            <Point>3</Point>
            <Normal>-1 0 0</Normal>
        </Plane>
        <Plane id="3">
            <Material>3</Material>
            <Point>4</Point>
            <Normal>0 1 0</Normal>
        </Plane>
    </Objects>
</Scene>

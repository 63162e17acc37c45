<!-- bench/data/sphere_4k.xml: one small sphere in a 3840x2160 frame. Almost
     every ray misses, so an 8x8 tile costs microseconds to render: what is
     measured is how fast tiles can be handed out and taken back. -->
<Scene>
    <BackgroundColor>10 10 20</BackgroundColor>
    <Cameras>
        <Camera id="1">
            <Position>0 0 5</Position>
            <Gaze>0 0 -1</Gaze>
            <Up>0 1 0</Up>
            <NearPlane>-1.7777778 1.7777778 -1 1</NearPlane>
            <NearDistance>2</NearDistance>
            <ImageResolution>3840 2160</ImageResolution>
            <ImageName>sphere_4k.png</ImageName>
        </Camera>
    </Cameras>
    <Lights>
        <AmbientLight>20 20 20</AmbientLight>
        <PointLight id="1">
            <Position>3 3 5</Position>
            <Intensity>2000 2000 2000</Intensity>
        </PointLight>
    </Lights>
    <Materials>
        <Material id="1">
            <AmbientReflectance>1 1 1</AmbientReflectance>
            <DiffuseReflectance>0.8 0.3 0.2</DiffuseReflectance>
            <SpecularReflectance>1 1 1</SpecularReflectance>
            <PhongExponent>50</PhongExponent>
        </Material>
    </Materials>
    <VertexData>0 0 0</VertexData>
    <Objects>
        <Sphere id="1">
            <Material>1</Material>
            <Center>1</Center>
            <Radius>0.2</Radius>
        </Sphere>
    </Objects>
</Scene>

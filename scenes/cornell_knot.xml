<!-- Cornell knot: a closed box room (red wall left, green wall right, white floor, ceiling,
     back wall and a white wall behind the camera) with a glass torus knot and a polished
     silver blob, lit by a point light high in the room plus a weak fill light beside the
     camera. Shows the look-at camera (GazePoint, FovY), walls written as inline
     Faces over VertexData, a dielectric knot seen through itself (refraction, total
     internal reflection and a faint Beer's-law tint) and a conductor with Fresnel
     reflecting the coloured walls.
     800x800, MaxRecursionDepth 6. Meshes: meshes/knot.ply, meshes/blob.ply (run `make`). -->
<Scene>
    <MaxRecursionDepth>6</MaxRecursionDepth>
    <BackgroundColor>0 0 0</BackgroundColor>
    <ShadowRayEpsilon>1e-3</ShadowRayEpsilon>
    <IntersectionTestEpsilon>1e-6</IntersectionTestEpsilon>

    <Cameras>
        <Camera id="1" type="lookAt">
            <Position>0 1.8 4.3</Position>
            <GazePoint>0 1.5 0</GazePoint>
            <Up>0 1 0</Up>
            <FovY>52</FovY>
            <NearDistance>1</NearDistance>
            <ImageResolution>800 800</ImageResolution>
            <ImageName>cornell_knot.png</ImageName>
        </Camera>
    </Cameras>

    <Lights>
        <AmbientLight>20 20 20</AmbientLight>
        <PointLight id="1">
            <Position>0 3.3 0.9</Position>
            <Intensity>2300 2200 2000</Intensity>
        </PointLight>
        <PointLight id="2">
            <Position>0.3 2.4 4.1</Position>
            <Intensity>450 450 500</Intensity>
        </PointLight>
    </Lights>

    <Materials>
        <!-- 1 white walls, floor, ceiling -->
        <Material id="1">
            <AmbientReflectance>0.6 0.6 0.6</AmbientReflectance>
            <DiffuseReflectance>0.72 0.71 0.68</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
        <!-- 2 red wall -->
        <Material id="2">
            <AmbientReflectance>0.45 0.07 0.05</AmbientReflectance>
            <DiffuseReflectance>0.55 0.09 0.07</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
        <!-- 3 green wall -->
        <Material id="3">
            <AmbientReflectance>0.09 0.38 0.10</AmbientReflectance>
            <DiffuseReflectance>0.10 0.46 0.12</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
        </Material>
        <!-- 4 glass, very slightly blue-green -->
        <Material id="4" type="dielectric">
            <AmbientReflectance>0 0 0</AmbientReflectance>
            <DiffuseReflectance>0 0 0</DiffuseReflectance>
            <SpecularReflectance>0 0 0</SpecularReflectance>
            <RefractionIndex>1.5</RefractionIndex>
            <AbsorptionCoefficient>0.35 0.08 0.12</AbsorptionCoefficient>
        </Material>
        <!-- 5 polished silver -->
        <Material id="5" type="conductor">
            <AmbientReflectance>0.05 0.05 0.05</AmbientReflectance>
            <DiffuseReflectance>0.06 0.06 0.06</DiffuseReflectance>
            <SpecularReflectance>0.7 0.7 0.7</SpecularReflectance>
            <PhongExponent>200</PhongExponent>
            <MirrorReflectance>0.92 0.92 0.95</MirrorReflectance>
            <RefractionIndex>0.15</RefractionIndex>
            <AbsorptionIndex>3.6</AbsorptionIndex>
        </Material>
    </Materials>

    <Transformations>
        <!-- glass knot, standing, turned a little -->
        <Rotation id="1">-30 0 1 0</Rotation>
        <Translation id="1">-0.6 0.87 -0.6</Translation>
        <!-- silver blob -->
        <Scaling id="1">0.55 0.55 0.55</Scaling>
        <Rotation id="2">70 0 1 0</Rotation>
        <Translation id="2">0.95 0.59 0.1</Translation>
    </Transformations>

    <VertexData>
        -2 0 -2
         2 0 -2
         2 0 4.5
        -2 0 4.5
        -2 4 -2
         2 4 -2
         2 4 4.5
        -2 4 4.5
    </VertexData>

    <Objects>
        <!-- floor, ceiling, back wall, wall behind the camera (all white) -->
        <Mesh id="1">
            <Material>1</Material>
            <Faces>
                1 4 3  1 3 2
                5 6 7  5 7 8
                1 2 6  1 6 5
                3 4 8  3 8 7
            </Faces>
        </Mesh>
        <!-- left wall, red -->
        <Mesh id="2">
            <Material>2</Material>
            <Faces>
                1 5 8  1 8 4
            </Faces>
        </Mesh>
        <!-- right wall, green -->
        <Mesh id="3">
            <Material>3</Material>
            <Faces>
                2 3 7  2 7 6
            </Faces>
        </Mesh>
        <Mesh id="4" shadingMode="smooth">
            <Material>4</Material>
            <Transformations>r1 t1</Transformations>
            <Faces plyFile="meshes/knot.ply"/>
        </Mesh>
        <Mesh id="5" shadingMode="smooth">
            <Material>5</Material>
            <Transformations>s1 r2 t2</Transformations>
            <Faces plyFile="meshes/blob.ply"/>
        </Mesh>
    </Objects>
</Scene>

<!-- Terrain flyover: an island landscape seen by two cameras (two images).
     meshes/terrain.ply, scaled to 32x32 units with its heights stretched 1.5x, smooth
     shaded, in a reflective water plane that floods its valleys; on the dry land stand
     148 MeshInstances (resetTransform="true", each with its own Scaling, Rotation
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
        <Translation id="1">4.6 2.7437 8.3</Translation>
        <!-- boulder by the lake -->
        <Scaling id="3">1.1 0.75 1.0</Scaling>
        <Rotation id="2">20 0 1 0</Rotation>
        <Translation id="2">-5 -0.503 -1.5</Translation>
        <!-- the instances, generated -->
        <Scaling id="4">0.4127 0.1884 0.3182</Scaling>
        <Rotation id="3">152.0529 0 1 0</Rotation>
        <Translation id="3">9.0112 1.5538 8.1803</Translation>
        <Scaling id="5">0.3006 0.1931 0.2332</Scaling>
        <Rotation id="4">102.2808 0 1 0</Rotation>
        <Translation id="4">1.8848 0.4127 -4.0398</Translation>
        <Scaling id="6">0.5381 0.3614 0.503</Scaling>
        <Rotation id="5">185.4244 0 1 0</Rotation>
        <Translation id="5">-9.3611 -0.0684 -13.298</Translation>
        <Scaling id="7">0.4495 0.3014 0.3216</Scaling>
        <Rotation id="6">33.6679 0 1 0</Rotation>
        <Translation id="6">-2.6597 0.2921 8.4995</Translation>
        <Scaling id="8">0.5301 0.3277 0.4007</Scaling>
        <Rotation id="7">280.6312 0 1 0</Rotation>
        <Translation id="7">-8.3735 0.8859 -14.3165</Translation>
        <Scaling id="9">0.4401 0.3052 0.3488</Scaling>
        <Rotation id="8">242.0961 0 1 0</Rotation>
        <Translation id="8">13.095 -0.2952 5.1008</Translation>
        <Scaling id="10">0.4981 0.2552 0.4714</Scaling>
        <Rotation id="9">304.6423 0 1 0</Rotation>
        <Translation id="9">14.0622 -0.0175 -10.6666</Translation>
        <Scaling id="11">0.4566 0.2249 0.322</Scaling>
        <Rotation id="10">15.8842 0 1 0</Rotation>
        <Translation id="10">13.3367 0.4536 8.9753</Translation>
        <Scaling id="12">0.2358 0.1498 0.1872</Scaling>
        <Rotation id="11">54.6359 0 1 0</Rotation>
        <Translation id="11">0.6629 0.2616 10.5478</Translation>
        <Scaling id="13">0.5447 0.2595 0.4722</Scaling>
        <Rotation id="12">149.1835 0 1 0</Rotation>
        <Translation id="12">0.2288 1.5693 7.1971</Translation>
        <Scaling id="14">0.3389 0.181 0.286</Scaling>
        <Rotation id="13">77.7372 0 1 0</Rotation>
        <Translation id="13">12.095 0.4591 8.0632</Translation>
        <Scaling id="15">0.456 0.2088 0.3331</Scaling>
        <Rotation id="14">344.8716 0 1 0</Rotation>
        <Translation id="14">0.2332 -0.6021 -14.0293</Translation>
        <Scaling id="16">0.3679 0.1787 0.3303</Scaling>
        <Rotation id="15">52.464 0 1 0</Rotation>
        <Translation id="15">10.4662 1.028 7.5749</Translation>
        <Scaling id="17">0.3865 0.2091 0.3177</Scaling>
        <Rotation id="16">317.5889 0 1 0</Rotation>
        <Translation id="16">4.8357 -0.6381 -9.7628</Translation>
        <Scaling id="18">0.5076 0.3037 0.487</Scaling>
        <Rotation id="17">138.8334 0 1 0</Rotation>
        <Translation id="17">-12.8637 0.9912 -14.3598</Translation>
        <Scaling id="19">0.2302 0.1355 0.172</Scaling>
        <Rotation id="18">336.5566 0 1 0</Rotation>
        <Translation id="18">3.2265 -0.4838 -5.9616</Translation>
        <Scaling id="20">0.2663 0.1554 0.2037</Scaling>
        <Rotation id="19">348.9809 0 1 0</Rotation>
        <Translation id="19">4.0495 -0.3702 -7.5722</Translation>
        <Scaling id="21">0.5167 0.3007 0.4411</Scaling>
        <Rotation id="20">209.7877 0 1 0</Rotation>
        <Translation id="20">9.5927 0.1961 3.3399</Translation>
        <Scaling id="22">0.4036 0.2601 0.3528</Scaling>
        <Rotation id="21">152.5333 0 1 0</Rotation>
        <Translation id="21">9.1248 1.5028 5.7399</Translation>
        <Scaling id="23">0.3637 0.1875 0.3103</Scaling>
        <Rotation id="22">153.1527 0 1 0</Rotation>
        <Translation id="22">-4.2745 -0.3404 5.1872</Translation>
        <Scaling id="24">0.3205 0.2199 0.2947</Scaling>
        <Rotation id="23">97.0547 0 1 0</Rotation>
        <Translation id="23">3.727 -0.5787 -9.9267</Translation>
        <Scaling id="25">0.4341 0.2429 0.4014</Scaling>
        <Rotation id="24">99.2474 0 1 0</Rotation>
        <Translation id="24">-11.9518 0.3512 -12.9215</Translation>
        <Scaling id="26">0.5063 0.3167 0.4403</Scaling>
        <Rotation id="25">19.6792 0 1 0</Rotation>
        <Translation id="25">10.2478 1.3705 10.5195</Translation>
        <Scaling id="27">0.3719 0.2272 0.3532</Scaling>
        <Rotation id="26">239.6184 0 1 0</Rotation>
        <Translation id="26">4.2412 -0.1016 -5.2331</Translation>
        <Scaling id="28">0.5462 0.3622 0.4559</Scaling>
        <Rotation id="27">278.1002 0 1 0</Rotation>
        <Translation id="27">-8.9989 -0.3529 -3.2872</Translation>
        <Scaling id="29">0.3865 0.256 0.3319</Scaling>
        <Rotation id="28">215.3717 0 1 0</Rotation>
        <Translation id="28">6.6636 0.0232 -3.7548</Translation>
        <Scaling id="30">0.5109 0.2649 0.4683</Scaling>
        <Rotation id="29">165.0528 0 1 0</Rotation>
        <Translation id="29">11.5884 1.0065 9.7638</Translation>
        <Scaling id="31">0.4567 0.3161 0.3968</Scaling>
        <Rotation id="30">320.2299 0 1 0</Rotation>
        <Translation id="30">-6.9765 -0.4246 5.4031</Translation>
        <Scaling id="32">0.3211 0.1554 0.2616</Scaling>
        <Rotation id="31">179.6727 0 1 0</Rotation>
        <Translation id="31">9.5894 -0.528 -0.869</Translation>
        <Scaling id="33">0.3246 0.1558 0.2776</Scaling>
        <Rotation id="32">100.9379 0 1 0</Rotation>
        <Translation id="32">-13.3843 -0.1317 -2.3518</Translation>
        <Scaling id="34">0.3383 0.1532 0.2587</Scaling>
        <Rotation id="33">63.4165 0 1 0</Rotation>
        <Translation id="33">3.9584 0.4396 12.9107</Translation>
        <Scaling id="35">0.4427 0.2486 0.3438</Scaling>
        <Rotation id="34">266.9676 0 1 0</Rotation>
        <Translation id="34">-10.9456 -0.4448 2.021</Translation>
        <Scaling id="36">0.2674 0.186 0.1922</Scaling>
        <Rotation id="35">222.2894 0 1 0</Rotation>
        <Translation id="35">-10.8647 -0.0518 0.1806</Translation>
        <Scaling id="37">0.2424 0.1463 0.2171</Scaling>
        <Rotation id="36">9.9511 0 1 0</Rotation>
        <Translation id="36">7.2921 0.3379 14.4321</Translation>
        <Scaling id="38">0.5093 0.3347 0.4959</Scaling>
        <Rotation id="37">349.333 0 1 0</Rotation>
        <Translation id="37">-3.3681 -0.4553 -8.187</Translation>
        <Scaling id="39">0.2998 0.1911 0.2711</Scaling>
        <Rotation id="38">209.8268 0 1 0</Rotation>
        <Translation id="38">4.6752 0.303 -3.6126</Translation>
        <Scaling id="40">0.3197 0.1862 0.255</Scaling>
        <Rotation id="39">314.2297 0 1 0</Rotation>
        <Translation id="39">0.8141 -0.3019 2.5101</Translation>
        <Scaling id="41">0.3087 0.1723 0.2561</Scaling>
        <Rotation id="40">17.9932 0 1 0</Rotation>
        <Translation id="40">-5.0803 0.2438 -14.2949</Translation>
        <Scaling id="42">0.2288 0.1193 0.2262</Scaling>
        <Rotation id="41">347.9681 0 1 0</Rotation>
        <Translation id="41">0.1339 -0.6381 -0.6941</Translation>
        <Scaling id="43">0.2534 0.1517 0.1989</Scaling>
        <Rotation id="42">139.214 0 1 0</Rotation>
        <Translation id="42">10.1149 1.1589 12.433</Translation>
        <Scaling id="44">0.3723 0.2012 0.3021</Scaling>
        <Rotation id="43">232.6944 0 1 0</Rotation>
        <Translation id="43">-0.9973 0.8794 5.2202</Translation>
        <Scaling id="45">0.5153 0.2749 0.3755</Scaling>
        <Rotation id="44">328.2615 0 1 0</Rotation>
        <Translation id="44">-11.7711 0.1061 7.274</Translation>
        <Scaling id="46">0.2598 0.1627 0.2333</Scaling>
        <Rotation id="45">109.2276 0 1 0</Rotation>
        <Translation id="45">-7.2111 -0.4292 -3.0162</Translation>
        <Scaling id="47">0.5261 0.3539 0.4412</Scaling>
        <Rotation id="46">12.9255 0 1 0</Rotation>
        <Translation id="46">-10.4865 -0.3938 5.8143</Translation>
        <Scaling id="48">0.444 0.2582 0.3405</Scaling>
        <Rotation id="47">243.015 0 1 0</Rotation>
        <Translation id="47">8.383 1.024 12.9566</Translation>
        <Scaling id="49">0.5366 0.3629 0.5021</Scaling>
        <Rotation id="48">275.1924 0 1 0</Rotation>
        <Translation id="48">8.0609 0.3863 2.2842</Translation>
        <Scaling id="50">0.2825 0.1706 0.2717</Scaling>
        <Rotation id="49">356.7106 0 1 0</Rotation>
        <Translation id="49">6.7354 0.2974 2.8225</Translation>
        <Scaling id="51">0.2804 0.14 0.264</Scaling>
        <Rotation id="50">165.4364 0 1 0</Rotation>
        <Translation id="50">6.9756 -0.669 -2.2564</Translation>
        <Scaling id="52">0.3236 0.1556 0.3056</Scaling>
        <Rotation id="51">345.2206 0 1 0</Rotation>
        <Translation id="51">13.9393 0.2142 13.3114</Translation>
        <Scaling id="53">0.5231 0.2867 0.432</Scaling>
        <Rotation id="52">354.4871 0 1 0</Rotation>
        <Translation id="52">-13.7027 -0.5154 6.7565</Translation>
        <Scaling id="54">0.474 0.2166 0.3454</Scaling>
        <Rotation id="53">306.7206 0 1 0</Rotation>
        <Translation id="53">-12.8283 -0.5529 4.1672</Translation>
        <Scaling id="55">0.3227 0.1655 0.2975</Scaling>
        <Rotation id="54">205.9836 0 1 0</Rotation>
        <Translation id="54">-1.8536 -0.1489 11.1745</Translation>
        <Scaling id="56">0.4804 0.2484 0.3637</Scaling>
        <Rotation id="55">9.8204 0 1 0</Rotation>
        <Translation id="55">-6.5994 -0.1419 -12.8519</Translation>
        <Scaling id="57">0.2277 0.1386 0.2208</Scaling>
        <Rotation id="56">244.1044 0 1 0</Rotation>
        <Translation id="56">13.2231 0.884 7.7862</Translation>
        <Scaling id="58">0.2921 0.1426 0.2888</Scaling>
        <Rotation id="57">161.5732 0 1 0</Rotation>
        <Translation id="57">-7.9589 -0.2138 6.7623</Translation>
        <Scaling id="59">0.3158 0.1764 0.2885</Scaling>
        <Rotation id="58">284.8374 0 1 0</Rotation>
        <Translation id="58">-11.0487 -0.3805 3.1973</Translation>
        <Scaling id="60">0.2329 0.1559 0.2195</Scaling>
        <Rotation id="59">62.7643 0 1 0</Rotation>
        <Translation id="59">-8.8003 -0.5202 12.1372</Translation>
        <Scaling id="61">0.5462 0.2818 0.5299</Scaling>
        <Rotation id="60">106.011 0 1 0</Rotation>
        <Translation id="60">5.8943 -0.4381 0.6035</Translation>
        <Scaling id="62">0.3518 0.1899 0.3035</Scaling>
        <Rotation id="61">326.3058 0 1 0</Rotation>
        <Translation id="61">-2.436 -0.4935 2.2264</Translation>
        <Scaling id="63">0.3557 0.2064 0.3368</Scaling>
        <Rotation id="62">144.8372 0 1 0</Rotation>
        <Translation id="62">-11.8751 -0.5598 10.936</Translation>
        <Scaling id="64">0.2564 0.1178 0.2332</Scaling>
        <Rotation id="63">53.8308 0 1 0</Rotation>
        <Translation id="63">-8.8781 -0.5022 7.357</Translation>
        <Scaling id="65">0.2914 0.1668 0.2878</Scaling>
        <Rotation id="64">233.7765 0 1 0</Rotation>
        <Translation id="64">-12.6382 0.2138 -1.6035</Translation>
        <Scaling id="66">0.3687 0.3316 0.3687</Scaling>
        <Rotation id="65">239.359 0 1 0</Rotation>
        <Translation id="65">5.5794 0.043 -2.8834</Translation>
        <Scaling id="67">0.2716 0.2596 0.2716</Scaling>
        <Rotation id="66">42.3906 0 1 0</Rotation>
        <Translation id="66">10.2131 -0.472 2.0529</Translation>
        <Scaling id="68">0.2965 0.2933 0.2965</Scaling>
        <Rotation id="67">283.5362 0 1 0</Rotation>
        <Translation id="67">-11.2098 -0.4356 4.1821</Translation>
        <Scaling id="69">0.4045 0.3811 0.4045</Scaling>
        <Rotation id="68">255.9486 0 1 0</Rotation>
        <Translation id="68">12.1075 1.1902 10.9786</Translation>
        <Scaling id="70">0.3574 0.2916 0.3574</Scaling>
        <Rotation id="69">130.1018 0 1 0</Rotation>
        <Translation id="69">-14.4607 0.4918 -14.08</Translation>
        <Scaling id="71">0.3653 0.2997 0.3653</Scaling>
        <Rotation id="70">335.0519 0 1 0</Rotation>
        <Translation id="70">7.7385 1.2601 4.6238</Translation>
        <Scaling id="72">0.409 0.3764 0.409</Scaling>
        <Rotation id="71">42.4277 0 1 0</Rotation>
        <Translation id="71">2.5673 -0.3267 -2.3748</Translation>
        <Scaling id="73">0.4279 0.3611 0.4279</Scaling>
        <Rotation id="72">276.1784 0 1 0</Rotation>
        <Translation id="72">2.4599 -0.3859 13.9807</Translation>
        <Scaling id="74">0.2983 0.2671 0.2983</Scaling>
        <Rotation id="73">50.618 0 1 0</Rotation>
        <Translation id="73">-5.0808 -0.3204 8.8336</Translation>
        <Scaling id="75">0.3801 0.3051 0.3801</Scaling>
        <Rotation id="74">284.0775 0 1 0</Rotation>
        <Translation id="74">10.7232 -0.0701 4.9183</Translation>
        <Scaling id="76">0.3828 0.3513 0.3828</Scaling>
        <Rotation id="75">91.3246 0 1 0</Rotation>
        <Translation id="75">-3.937 -0.3874 11.5885</Translation>
        <Scaling id="77">0.411 0.3767 0.411</Scaling>
        <Rotation id="76">15.9651 0 1 0</Rotation>
        <Translation id="76">7.5376 -0.458 -13.4023</Translation>
        <Scaling id="78">0.3344 0.2715 0.3344</Scaling>
        <Rotation id="77">218.0758 0 1 0</Rotation>
        <Translation id="77">-3.5744 -0.3859 -11.6126</Translation>
        <Scaling id="79">0.343 0.3017 0.343</Scaling>
        <Rotation id="78">95.6083 0 1 0</Rotation>
        <Translation id="78">8.2263 -0.2571 -12.196</Translation>
        <Scaling id="80">0.3238 0.3121 0.3238</Scaling>
        <Rotation id="79">301.0025 0 1 0</Rotation>
        <Translation id="79">5.4591 -0.4631 -1.2731</Translation>
        <Scaling id="81">0.4332 0.3604 0.4332</Scaling>
        <Rotation id="80">357.5827 0 1 0</Rotation>
        <Translation id="80">2.3563 -0.0027 12.2987</Translation>
        <Scaling id="82">0.3694 0.3162 0.3694</Scaling>
        <Rotation id="81">231.2453 0 1 0</Rotation>
        <Translation id="81">4.3021 0.0665 2.6078</Translation>
        <Scaling id="83">0.3875 0.3145 0.3875</Scaling>
        <Rotation id="82">160.5269 0 1 0</Rotation>
        <Translation id="82">-0.496 1.2837 8.5277</Translation>
        <Scaling id="84">0.3336 0.3137 0.3336</Scaling>
        <Rotation id="83">155.1417 0 1 0</Rotation>
        <Translation id="83">14.0111 0.4475 6.276</Translation>
        <Scaling id="85">0.4118 0.3321 0.4118</Scaling>
        <Rotation id="84">234.9199 0 1 0</Rotation>
        <Translation id="84">-12.3489 -0.2931 3.0122</Translation>
        <Scaling id="86">0.331 0.2958 0.331</Scaling>
        <Rotation id="85">81.0872 0 1 0</Rotation>
        <Translation id="85">10.9528 0.8598 6.5553</Translation>
        <Scaling id="87">0.2622 0.2304 0.2622</Scaling>
        <Rotation id="86">186.0211 0 1 0</Rotation>
        <Translation id="86">14.3691 0.3836 11.1152</Translation>
        <Scaling id="88">0.35 0.2842 0.35</Scaling>
        <Rotation id="87">270.2912 0 1 0</Rotation>
        <Translation id="87">9.3507 -0.4506 -1.8791</Translation>
        <Scaling id="89">0.2958 0.2685 0.2958</Scaling>
        <Rotation id="88">43.3303 0 1 0</Rotation>
        <Translation id="88">-13.0475 0.2417 0.9717</Translation>
        <Scaling id="90">0.2808 0.2753 0.2808</Scaling>
        <Rotation id="89">157.6664 0 1 0</Rotation>
        <Translation id="89">-0.5882 0.0808 11.039</Translation>
        <Scaling id="91">0.4424 0.4037 0.4424</Scaling>
        <Rotation id="90">240.9365 0 1 0</Rotation>
        <Translation id="90">0.5959 0.427 4.283</Translation>
        <Scaling id="92">0.3942 0.3587 0.3942</Scaling>
        <Rotation id="91">270.1443 0 1 0</Rotation>
        <Translation id="91">-11.7933 -0.0783 1.1807</Translation>
        <Scaling id="93">0.3544 0.2887 0.3544</Scaling>
        <Rotation id="92">318.4094 0 1 0</Rotation>
        <Translation id="92">-0.0042 -0.0847 -4.2227</Translation>
        <Scaling id="94">0.4422 0.4099 0.4422</Scaling>
        <Rotation id="93">209.4892 0 1 0</Rotation>
        <Translation id="93">2.9824 -0.3761 1.8349</Translation>
        <Scaling id="95">0.2949 0.252 0.2949</Scaling>
        <Rotation id="94">314.0111 0 1 0</Rotation>
        <Translation id="94">-6.7244 -0.6028 11.3417</Translation>
        <Scaling id="96">0.2622 0.2166 0.2622</Scaling>
        <Rotation id="95">210.3048 0 1 0</Rotation>
        <Translation id="95">13.8245 -0.2642 -13.7102</Translation>
        <Scaling id="97">0.3699 0.3045 0.3699</Scaling>
        <Rotation id="96">208.9601 0 1 0</Rotation>
        <Translation id="96">-7.0181 -0.441 9.0263</Translation>
        <Scaling id="98">0.3604 0.2963 0.3604</Scaling>
        <Rotation id="97">89.7776 0 1 0</Rotation>
        <Translation id="97">2.4982 -0.4732 -10.2717</Translation>
        <Scaling id="99">0.2887 0.2421 0.2887</Scaling>
        <Rotation id="98">347.8574 0 1 0</Rotation>
        <Translation id="98">-12.3395 0.0572 5.9899</Translation>
        <Scaling id="100">0.3649 0.3039 0.3649</Scaling>
        <Rotation id="99">147.6785 0 1 0</Rotation>
        <Translation id="99">12.3264 0.6266 13.8349</Translation>
        <Scaling id="101">0.3671 0.2957 0.3671</Scaling>
        <Rotation id="100">127.1216 0 1 0</Rotation>
        <Translation id="100">1.8464 -0.5922 -11.9816</Translation>
        <Scaling id="102">0.4468 0.3619 0.4468</Scaling>
        <Rotation id="101">114.0164 0 1 0</Rotation>
        <Translation id="101">-9.6727 -0.4839 4.1221</Translation>
        <Scaling id="103">0.2883 0.2763 0.2883</Scaling>
        <Rotation id="102">291.914 0 1 0</Rotation>
        <Translation id="102">-0.5047 -0.2915 -5.4518</Translation>
        <Scaling id="104">0.2871 0.287 0.2871</Scaling>
        <Rotation id="103">95.8943 0 1 0</Rotation>
        <Translation id="103">-11.1693 -0.4486 -1.7875</Translation>
        <Scaling id="105">0.3163 0.3145 0.3163</Scaling>
        <Rotation id="104">287.3976 0 1 0</Rotation>
        <Translation id="104">0.8336 -0.1659 -2.5623</Translation>
        <Scaling id="106">0.3103 0.3103 0.3103</Scaling>
        <Rotation id="105">146.7945 0 1 0</Rotation>
        <Translation id="105">-13.7206 -0.0997 13.1603</Translation>
        <Scaling id="107">0.326 0.326 0.326</Scaling>
        <Rotation id="106">343.8861 0 1 0</Rotation>
        <Translation id="106">1.0742 -0.4759 -0.8747</Translation>
        <Scaling id="108">0.4117 0.4117 0.4117</Scaling>
        <Rotation id="107">238.5863 0 1 0</Rotation>
        <Translation id="107">3.825 0.6482 14.3126</Translation>
        <Scaling id="109">0.4117 0.4117 0.4117</Scaling>
        <Rotation id="108">126.2181 0 1 0</Rotation>
        <Translation id="108">-11.3101 -0.0024 9.4239</Translation>
        <Scaling id="110">0.4709 0.4709 0.4709</Scaling>
        <Rotation id="109">29.5859 0 1 0</Rotation>
        <Translation id="109">-14.4117 0.1496 -12.6284</Translation>
        <Scaling id="111">0.4248 0.4248 0.4248</Scaling>
        <Rotation id="110">214.5509 0 1 0</Rotation>
        <Translation id="110">-3.1 0.9134 6.3188</Translation>
        <Scaling id="112">0.4278 0.4278 0.4278</Scaling>
        <Rotation id="111">14.5364 0 1 0</Rotation>
        <Translation id="111">13.324 0.7019 10.7136</Translation>
        <Scaling id="113">0.3841 0.3841 0.3841</Scaling>
        <Rotation id="112">299.5386 0 1 0</Rotation>
        <Translation id="112">10.3375 -0.4714 -14.2568</Translation>
        <Scaling id="114">0.312 0.312 0.312</Scaling>
        <Rotation id="113">124.1795 0 1 0</Rotation>
        <Translation id="113">-3.6953 -0.4208 9.5058</Translation>
        <Scaling id="115">0.4581 0.4581 0.4581</Scaling>
        <Rotation id="114">327.391 0 1 0</Rotation>
        <Translation id="114">7.6635 -0.448 0.5371</Translation>
        <Scaling id="116">0.3428 0.3428 0.3428</Scaling>
        <Rotation id="115">71.036 0 1 0</Rotation>
        <Translation id="115">-12.4571 0.1082 9.8728</Translation>
        <Scaling id="117">0.3115 0.3115 0.3115</Scaling>
        <Rotation id="116">114.9623 0 1 0</Rotation>
        <Translation id="116">12.6899 0.4578 6.5813</Translation>
        <Scaling id="118">0.4146 0.4146 0.4146</Scaling>
        <Rotation id="117">65.9901 0 1 0</Rotation>
        <Translation id="117">-10.1715 -0.303 11.9397</Translation>
        <Scaling id="119">0.3871 0.3871 0.3871</Scaling>
        <Rotation id="118">247.6947 0 1 0</Rotation>
        <Translation id="118">14.4561 0.5693 5.1129</Translation>
        <Scaling id="120">0.4474 0.4474 0.4474</Scaling>
        <Rotation id="119">39.2654 0 1 0</Rotation>
        <Translation id="119">6.1196 -0.3107 -5.0681</Translation>
        <Scaling id="121">0.3222 0.3222 0.3222</Scaling>
        <Rotation id="120">76.3033 0 1 0</Rotation>
        <Translation id="120">-9.1823 -0.2183 8.9124</Translation>
        <Scaling id="122">0.3032 0.3032 0.3032</Scaling>
        <Rotation id="121">189.9451 0 1 0</Rotation>
        <Translation id="121">0.9145 0.0357 11.9706</Translation>
        <Scaling id="123">0.3067 0.3067 0.3067</Scaling>
        <Rotation id="122">129.4858 0 1 0</Rotation>
        <Translation id="122">9.182 -0.4003 0.2977</Translation>
        <Scaling id="124">0.3487 0.3487 0.3487</Scaling>
        <Rotation id="123">351.483 0 1 0</Rotation>
        <Translation id="123">5.3563 -0.5368 -7.7002</Translation>
        <Scaling id="125">0.3647 0.3647 0.3647</Scaling>
        <Rotation id="124">254.943 0 1 0</Rotation>
        <Translation id="124">3.0106 -0.484 -12.8397</Translation>
        <Scaling id="126">0.4314 0.4314 0.4314</Scaling>
        <Rotation id="125">288.928 0 1 0</Rotation>
        <Translation id="125">-3.681 0.3134 -14.376</Translation>
        <Scaling id="127">0.3327 0.3327 0.3327</Scaling>
        <Rotation id="126">236.5906 0 1 0</Rotation>
        <Translation id="126">-10.2836 -0.0327 7.8313</Translation>
        <Scaling id="128">0.3103 0.3103 0.3103</Scaling>
        <Rotation id="127">117.7802 0 1 0</Rotation>
        <Translation id="127">7.1117 1.4623 11.6632</Translation>
        <Scaling id="129">0.3305 0.3305 0.3305</Scaling>
        <Rotation id="128">328.8419 0 1 0</Rotation>
        <Translation id="128">-13.505 -0.3387 2.4749</Translation>
        <Scaling id="130">0.4415 0.4415 0.4415</Scaling>
        <Rotation id="129">342.4437 0 1 0</Rotation>
        <Translation id="129">-13.694 -0.4137 -10.3654</Translation>
        <Scaling id="131">0.3295 0.3295 0.3295</Scaling>
        <Rotation id="130">245.0762 0 1 0</Rotation>
        <Translation id="130">14.2941 0.7594 7.8336</Translation>
        <Scaling id="132">0.4433 0.4433 0.4433</Scaling>
        <Rotation id="131">31.448 0 1 0</Rotation>
        <Translation id="131">7.0317 -0.2318 -12.2363</Translation>
        <Scaling id="133">0.429 0.429 0.429</Scaling>
        <Rotation id="132">299.11 0 1 0</Rotation>
        <Translation id="132">9.2735 -0.4378 -4.2206</Translation>
        <Scaling id="134">0.4148 0.4148 0.4148</Scaling>
        <Rotation id="133">190.4069 0 1 0</Rotation>
        <Translation id="133">-1.1311 -0.2971 1.497</Translation>
        <Scaling id="135">0.341 0.341 0.341</Scaling>
        <Rotation id="134">315.4652 0 1 0</Rotation>
        <Translation id="134">14.4665 -0.4173 -8.5051</Translation>
        <Scaling id="136">0.4298 0.4298 0.4298</Scaling>
        <Rotation id="135">126.0678 0 1 0</Rotation>
        <Translation id="135">-14.4446 0.2702 0.4793</Translation>
        <Scaling id="137">0.4123 0.4123 0.4123</Scaling>
        <Rotation id="136">132.366 0 1 0</Rotation>
        <Translation id="136">-1.4965 -0.2948 3.3369</Translation>
        <Scaling id="138">0.47 0.47 0.47</Scaling>
        <Rotation id="137">288.8605 0 1 0</Rotation>
        <Translation id="137">5.6495 0.5081 3.1577</Translation>
        <Scaling id="139">0.3653 0.3653 0.3653</Scaling>
        <Rotation id="138">190.3321 0 1 0</Rotation>
        <Translation id="138">3.9799 -0.3793 -8.8793</Translation>
        <Scaling id="140">0.42 0.42 0.42</Scaling>
        <Rotation id="139">-90 0 1 0</Rotation>
        <Translation id="139">7.2 2.0929 8.3</Translation>
        <Scaling id="141">0.42 0.42 0.42</Scaling>
        <Rotation id="140">-120 0 1 0</Rotation>
        <Translation id="140">6.8517 2.0134 9.6</Translation>
        <Scaling id="142">0.42 0.42 0.42</Scaling>
        <Rotation id="141">-150 0 1 0</Rotation>
        <Translation id="141">5.9 1.8121 10.5517</Translation>
        <Scaling id="143">0.42 0.42 0.42</Scaling>
        <Rotation id="142">-180 0 1 0</Rotation>
        <Translation id="142">4.6 1.2731 10.9</Translation>
        <Scaling id="144">0.42 0.42 0.42</Scaling>
        <Rotation id="143">150 0 1 0</Rotation>
        <Translation id="143">3.3 1.2836 10.5517</Translation>
        <Scaling id="145">0.42 0.42 0.42</Scaling>
        <Rotation id="144">120 0 1 0</Rotation>
        <Translation id="144">2.3483 1.2249 9.6</Translation>
        <Scaling id="146">0.42 0.42 0.42</Scaling>
        <Rotation id="145">90 0 1 0</Rotation>
        <Translation id="145">2 1.6092 8.3</Translation>
        <Scaling id="147">0.42 0.42 0.42</Scaling>
        <Rotation id="146">60 0 1 0</Rotation>
        <Translation id="146">2.3483 1.8508 7</Translation>
        <Scaling id="148">0.42 0.42 0.42</Scaling>
        <Rotation id="147">30 0 1 0</Rotation>
        <Translation id="147">3.3 1.003 6.0483</Translation>
        <Scaling id="149">0.42 0.42 0.42</Scaling>
        <Rotation id="148">0 0 1 0</Rotation>
        <Translation id="148">4.6 1.0181 5.7</Translation>
        <Scaling id="150">0.42 0.42 0.42</Scaling>
        <Rotation id="149">-30 0 1 0</Rotation>
        <Translation id="149">5.9 1.2536 6.0483</Translation>
        <Scaling id="151">0.42 0.42 0.42</Scaling>
        <Rotation id="150">-60 0 1 0</Rotation>
        <Translation id="150">6.8517 1.7085 7</Translation>
    </Transformations>

    <VertexData>
        0 -1.08 0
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
        <MeshInstance id="10" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s4 r3 t3</Transformations>
        </MeshInstance>
        <MeshInstance id="11" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s5 r4 t4</Transformations>
        </MeshInstance>
        <MeshInstance id="12" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s6 r5 t5</Transformations>
        </MeshInstance>
        <MeshInstance id="13" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s7 r6 t6</Transformations>
        </MeshInstance>
        <MeshInstance id="14" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s8 r7 t7</Transformations>
        </MeshInstance>
        <MeshInstance id="15" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s9 r8 t8</Transformations>
        </MeshInstance>
        <MeshInstance id="16" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s10 r9 t9</Transformations>
        </MeshInstance>
        <MeshInstance id="17" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s11 r10 t10</Transformations>
        </MeshInstance>
        <MeshInstance id="18" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s12 r11 t11</Transformations>
        </MeshInstance>
        <MeshInstance id="19" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s13 r12 t12</Transformations>
        </MeshInstance>
        <MeshInstance id="20" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s14 r13 t13</Transformations>
        </MeshInstance>
        <MeshInstance id="21" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s15 r14 t14</Transformations>
        </MeshInstance>
        <MeshInstance id="22" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s16 r15 t15</Transformations>
        </MeshInstance>
        <MeshInstance id="23" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s17 r16 t16</Transformations>
        </MeshInstance>
        <MeshInstance id="24" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s18 r17 t17</Transformations>
        </MeshInstance>
        <MeshInstance id="25" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s19 r18 t18</Transformations>
        </MeshInstance>
        <MeshInstance id="26" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s20 r19 t19</Transformations>
        </MeshInstance>
        <MeshInstance id="27" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s21 r20 t20</Transformations>
        </MeshInstance>
        <MeshInstance id="28" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s22 r21 t21</Transformations>
        </MeshInstance>
        <MeshInstance id="29" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s23 r22 t22</Transformations>
        </MeshInstance>
        <MeshInstance id="30" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s24 r23 t23</Transformations>
        </MeshInstance>
        <MeshInstance id="31" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s25 r24 t24</Transformations>
        </MeshInstance>
        <MeshInstance id="32" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s26 r25 t25</Transformations>
        </MeshInstance>
        <MeshInstance id="33" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s27 r26 t26</Transformations>
        </MeshInstance>
        <MeshInstance id="34" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s28 r27 t27</Transformations>
        </MeshInstance>
        <MeshInstance id="35" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s29 r28 t28</Transformations>
        </MeshInstance>
        <MeshInstance id="36" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s30 r29 t29</Transformations>
        </MeshInstance>
        <MeshInstance id="37" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s31 r30 t30</Transformations>
        </MeshInstance>
        <MeshInstance id="38" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s32 r31 t31</Transformations>
        </MeshInstance>
        <MeshInstance id="39" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s33 r32 t32</Transformations>
        </MeshInstance>
        <MeshInstance id="40" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s34 r33 t33</Transformations>
        </MeshInstance>
        <MeshInstance id="41" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s35 r34 t34</Transformations>
        </MeshInstance>
        <MeshInstance id="42" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s36 r35 t35</Transformations>
        </MeshInstance>
        <MeshInstance id="43" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s37 r36 t36</Transformations>
        </MeshInstance>
        <MeshInstance id="44" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s38 r37 t37</Transformations>
        </MeshInstance>
        <MeshInstance id="45" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s39 r38 t38</Transformations>
        </MeshInstance>
        <MeshInstance id="46" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s40 r39 t39</Transformations>
        </MeshInstance>
        <MeshInstance id="47" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s41 r40 t40</Transformations>
        </MeshInstance>
        <MeshInstance id="48" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s42 r41 t41</Transformations>
        </MeshInstance>
        <MeshInstance id="49" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s43 r42 t42</Transformations>
        </MeshInstance>
        <MeshInstance id="50" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s44 r43 t43</Transformations>
        </MeshInstance>
        <MeshInstance id="51" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s45 r44 t44</Transformations>
        </MeshInstance>
        <MeshInstance id="52" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s46 r45 t45</Transformations>
        </MeshInstance>
        <MeshInstance id="53" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s47 r46 t46</Transformations>
        </MeshInstance>
        <MeshInstance id="54" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s48 r47 t47</Transformations>
        </MeshInstance>
        <MeshInstance id="55" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s49 r48 t48</Transformations>
        </MeshInstance>
        <MeshInstance id="56" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s50 r49 t49</Transformations>
        </MeshInstance>
        <MeshInstance id="57" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s51 r50 t50</Transformations>
        </MeshInstance>
        <MeshInstance id="58" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s52 r51 t51</Transformations>
        </MeshInstance>
        <MeshInstance id="59" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s53 r52 t52</Transformations>
        </MeshInstance>
        <MeshInstance id="60" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s54 r53 t53</Transformations>
        </MeshInstance>
        <MeshInstance id="61" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s55 r54 t54</Transformations>
        </MeshInstance>
        <MeshInstance id="62" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s56 r55 t55</Transformations>
        </MeshInstance>
        <MeshInstance id="63" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s57 r56 t56</Transformations>
        </MeshInstance>
        <MeshInstance id="64" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s58 r57 t57</Transformations>
        </MeshInstance>
        <MeshInstance id="65" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s59 r58 t58</Transformations>
        </MeshInstance>
        <MeshInstance id="66" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s60 r59 t59</Transformations>
        </MeshInstance>
        <MeshInstance id="67" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s61 r60 t60</Transformations>
        </MeshInstance>
        <MeshInstance id="68" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s62 r61 t61</Transformations>
        </MeshInstance>
        <MeshInstance id="69" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>4</Material>
            <Transformations>s63 r62 t62</Transformations>
        </MeshInstance>
        <MeshInstance id="70" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s64 r63 t63</Transformations>
        </MeshInstance>
        <MeshInstance id="71" baseMeshId="2" resetTransform="true"><!-- rock -->
            <Material>5</Material>
            <Transformations>s65 r64 t64</Transformations>
        </MeshInstance>
        <MeshInstance id="72" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s66 r65 t65</Transformations>
        </MeshInstance>
        <MeshInstance id="73" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s67 r66 t66</Transformations>
        </MeshInstance>
        <MeshInstance id="74" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s68 r67 t67</Transformations>
        </MeshInstance>
        <MeshInstance id="75" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s69 r68 t68</Transformations>
        </MeshInstance>
        <MeshInstance id="76" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s70 r69 t69</Transformations>
        </MeshInstance>
        <MeshInstance id="77" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s71 r70 t70</Transformations>
        </MeshInstance>
        <MeshInstance id="78" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s72 r71 t71</Transformations>
        </MeshInstance>
        <MeshInstance id="79" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s73 r72 t72</Transformations>
        </MeshInstance>
        <MeshInstance id="80" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s74 r73 t73</Transformations>
        </MeshInstance>
        <MeshInstance id="81" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s75 r74 t74</Transformations>
        </MeshInstance>
        <MeshInstance id="82" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s76 r75 t75</Transformations>
        </MeshInstance>
        <MeshInstance id="83" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s77 r76 t76</Transformations>
        </MeshInstance>
        <MeshInstance id="84" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s78 r77 t77</Transformations>
        </MeshInstance>
        <MeshInstance id="85" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s79 r78 t78</Transformations>
        </MeshInstance>
        <MeshInstance id="86" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s80 r79 t79</Transformations>
        </MeshInstance>
        <MeshInstance id="87" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s81 r80 t80</Transformations>
        </MeshInstance>
        <MeshInstance id="88" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s82 r81 t81</Transformations>
        </MeshInstance>
        <MeshInstance id="89" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s83 r82 t82</Transformations>
        </MeshInstance>
        <MeshInstance id="90" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s84 r83 t83</Transformations>
        </MeshInstance>
        <MeshInstance id="91" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s85 r84 t84</Transformations>
        </MeshInstance>
        <MeshInstance id="92" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s86 r85 t85</Transformations>
        </MeshInstance>
        <MeshInstance id="93" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s87 r86 t86</Transformations>
        </MeshInstance>
        <MeshInstance id="94" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s88 r87 t87</Transformations>
        </MeshInstance>
        <MeshInstance id="95" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s89 r88 t88</Transformations>
        </MeshInstance>
        <MeshInstance id="96" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s90 r89 t89</Transformations>
        </MeshInstance>
        <MeshInstance id="97" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s91 r90 t90</Transformations>
        </MeshInstance>
        <MeshInstance id="98" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s92 r91 t91</Transformations>
        </MeshInstance>
        <MeshInstance id="99" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s93 r92 t92</Transformations>
        </MeshInstance>
        <MeshInstance id="100" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s94 r93 t93</Transformations>
        </MeshInstance>
        <MeshInstance id="101" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s95 r94 t94</Transformations>
        </MeshInstance>
        <MeshInstance id="102" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s96 r95 t95</Transformations>
        </MeshInstance>
        <MeshInstance id="103" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s97 r96 t96</Transformations>
        </MeshInstance>
        <MeshInstance id="104" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s98 r97 t97</Transformations>
        </MeshInstance>
        <MeshInstance id="105" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s99 r98 t98</Transformations>
        </MeshInstance>
        <MeshInstance id="106" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s100 r99 t99</Transformations>
        </MeshInstance>
        <MeshInstance id="107" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s101 r100 t100</Transformations>
        </MeshInstance>
        <MeshInstance id="108" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s102 r101 t101</Transformations>
        </MeshInstance>
        <MeshInstance id="109" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s103 r102 t102</Transformations>
        </MeshInstance>
        <MeshInstance id="110" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>6</Material>
            <Transformations>s104 r103 t103</Transformations>
        </MeshInstance>
        <MeshInstance id="111" baseMeshId="2" resetTransform="true"><!-- bush -->
            <Material>7</Material>
            <Transformations>s105 r104 t104</Transformations>
        </MeshInstance>
        <MeshInstance id="112" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>9</Material>
            <Transformations>s106 r105 t105</Transformations>
        </MeshInstance>
        <MeshInstance id="113" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>9</Material>
            <Transformations>s107 r106 t106</Transformations>
        </MeshInstance>
        <MeshInstance id="114" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s108 r107 t107</Transformations>
        </MeshInstance>
        <MeshInstance id="115" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s109 r108 t108</Transformations>
        </MeshInstance>
        <MeshInstance id="116" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>9</Material>
            <Transformations>s110 r109 t109</Transformations>
        </MeshInstance>
        <MeshInstance id="117" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s111 r110 t110</Transformations>
        </MeshInstance>
        <MeshInstance id="118" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s112 r111 t111</Transformations>
        </MeshInstance>
        <MeshInstance id="119" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s113 r112 t112</Transformations>
        </MeshInstance>
        <MeshInstance id="120" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s114 r113 t113</Transformations>
        </MeshInstance>
        <MeshInstance id="121" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s115 r114 t114</Transformations>
        </MeshInstance>
        <MeshInstance id="122" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>9</Material>
            <Transformations>s116 r115 t115</Transformations>
        </MeshInstance>
        <MeshInstance id="123" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s117 r116 t116</Transformations>
        </MeshInstance>
        <MeshInstance id="124" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s118 r117 t117</Transformations>
        </MeshInstance>
        <MeshInstance id="125" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s119 r118 t118</Transformations>
        </MeshInstance>
        <MeshInstance id="126" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s120 r119 t119</Transformations>
        </MeshInstance>
        <MeshInstance id="127" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s121 r120 t120</Transformations>
        </MeshInstance>
        <MeshInstance id="128" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s122 r121 t121</Transformations>
        </MeshInstance>
        <MeshInstance id="129" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s123 r122 t122</Transformations>
        </MeshInstance>
        <MeshInstance id="130" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s124 r123 t123</Transformations>
        </MeshInstance>
        <MeshInstance id="131" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s125 r124 t124</Transformations>
        </MeshInstance>
        <MeshInstance id="132" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>9</Material>
            <Transformations>s126 r125 t125</Transformations>
        </MeshInstance>
        <MeshInstance id="133" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s127 r126 t126</Transformations>
        </MeshInstance>
        <MeshInstance id="134" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s128 r127 t127</Transformations>
        </MeshInstance>
        <MeshInstance id="135" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s129 r128 t128</Transformations>
        </MeshInstance>
        <MeshInstance id="136" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s130 r129 t129</Transformations>
        </MeshInstance>
        <MeshInstance id="137" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s131 r130 t130</Transformations>
        </MeshInstance>
        <MeshInstance id="138" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s132 r131 t131</Transformations>
        </MeshInstance>
        <MeshInstance id="139" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s133 r132 t132</Transformations>
        </MeshInstance>
        <MeshInstance id="140" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s134 r133 t133</Transformations>
        </MeshInstance>
        <MeshInstance id="141" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>11</Material>
            <Transformations>s135 r134 t134</Transformations>
        </MeshInstance>
        <MeshInstance id="142" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s136 r135 t135</Transformations>
        </MeshInstance>
        <MeshInstance id="143" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s137 r136 t136</Transformations>
        </MeshInstance>
        <MeshInstance id="144" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>8</Material>
            <Transformations>s138 r137 t137</Transformations>
        </MeshInstance>
        <MeshInstance id="145" baseMeshId="1" resetTransform="true"><!-- knot -->
            <Material>10</Material>
            <Transformations>s139 r138 t138</Transformations>
        </MeshInstance>
        <MeshInstance id="146" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>8</Material>
            <Transformations>s140 r139 t139</Transformations>
        </MeshInstance>
        <MeshInstance id="147" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>9</Material>
            <Transformations>s141 r140 t140</Transformations>
        </MeshInstance>
        <MeshInstance id="148" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>10</Material>
            <Transformations>s142 r141 t141</Transformations>
        </MeshInstance>
        <MeshInstance id="149" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>11</Material>
            <Transformations>s143 r142 t142</Transformations>
        </MeshInstance>
        <MeshInstance id="150" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>8</Material>
            <Transformations>s144 r143 t143</Transformations>
        </MeshInstance>
        <MeshInstance id="151" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>9</Material>
            <Transformations>s145 r144 t144</Transformations>
        </MeshInstance>
        <MeshInstance id="152" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>10</Material>
            <Transformations>s146 r145 t145</Transformations>
        </MeshInstance>
        <MeshInstance id="153" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>11</Material>
            <Transformations>s147 r146 t146</Transformations>
        </MeshInstance>
        <MeshInstance id="154" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>8</Material>
            <Transformations>s148 r147 t147</Transformations>
        </MeshInstance>
        <MeshInstance id="155" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>9</Material>
            <Transformations>s149 r148 t148</Transformations>
        </MeshInstance>
        <MeshInstance id="156" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>10</Material>
            <Transformations>s150 r149 t149</Transformations>
        </MeshInstance>
        <MeshInstance id="157" baseMeshId="1" resetTransform="true"><!-- ring knot -->
            <Material>11</Material>
            <Transformations>s151 r150 t150</Transformations>
        </MeshInstance>
    </Objects>
</Scene>

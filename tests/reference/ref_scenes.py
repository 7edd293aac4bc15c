"""Small scenes for the Mitsuba harness tests: every primitive, both models.

The images are small (64x48) so each comparison takes a fraction of a
second once Dr.Jit's kernels are compiled (they are cached in ~/.drjit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OBJECTS = """
[[objects]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"

[[objects]]
type = "sphere"
center = [-1.3, 0.5, 0]
radius = 0.5
material = "red"

[[objects]]
type = "sphere"
center = [0, 0.5, -0.5]
radius = 0.5
material = "shiny"

[[objects]]
type = "sphere"
center = [1.2, 0.6, 0.5]
radius = 0.5
material = "glass"

[[objects]]
type = "box"
min = [-2.5, 0, -2]
max = [-1.8, 1, -1.3]
material = "red"

[[objects]]
type = "cylinder"
base = [1.8, 0, -1.5]
apex = [1.8, 1.5, -1.5]
radius = 0.3
material = "shiny"

[[objects]]
type = "cone"
base = [0.6, 0, -2]
apex = [0.6, 1.2, -2.0]
base_radius = 0.4
apex_radius = 0.1
material = "glass"

[[objects]]
type = "polygon"
vertices = [[-1, 0.01, 1], [0, 0.01, 1], [-0.5, 0.01, 1.4], [0, 0.01, 1.8], [-1, 0.01, 1.8]]
material = "red"

[[objects]]
type = "patch"
vertices = [[2, 0.2, 1], [3, 0.2, 1], [3, 1.2, 1], [2, 1.2, 1]]
normals = [[-0.3, 0, 1], [0.3, 0, 1], [0.3, 0.2, 1], [-0.3, 0.2, 1]]
material = "red"

[[objects]]
type = "triangle"
vertices = [[-3, 0, -3], [-2, 2, -3], [-1, 0, -3]]
material = "shiny"
"""

CLASSIC = """
[render]
model = "classic"
width = 64
height = 48
max_depth = 5
background = [0.1, 0.2, 0.3]
ambient = [0.1, 0.1, 0.1]

[camera]
eye = [0, 1.2, 5]
look_at = [0, 0.5, 0]
up = [0, 1, 0]
fov = 40
fov_axis = "y"

[[lights]]
type = "point"
position = [2, 4, 3]
intensity = [0.7, 0.7, 0.7]
ambient = [0.05, 0.02, 0.0]

[[lights]]
type = "point"
position = [-3, 3, 1]
intensity = [6, 5, 4]
falloff = true

[[lights]]
type = "directional"
direction = [-1, -2, -0.5]
intensity = [0.3, 0.3, 0.4]

[materials.floor]
color = [0.6, 0.6, 0.6]
ka = 0.3
kd = 0.7
ks = 0.2
shininess = 10
coef_refl = 0.2
texture = { type = "checker", color_a = [0.8, 0.8, 0.8], color_b = [0.2, 0.3, 0.2], size = 0.37 }

[materials.red]
color = [0.8, 0.1, 0.1]
ka = 0.2
kd = 0.8
ks = 0.5
shininess = 30

[materials.shiny]
color = [0.2, 0.2, 0.9]
ka = 0.1
kd = 0.3
ks = 0.7
shininess = 50
coef_refl = 0.6

[materials.glass]
color = [0.9, 0.9, 0.9]
kd = 0.1
ks = 0.6
shininess = 80
coef_refl = 0.1
coef_trans = 0.8
ior = 1.5
""" + OBJECTS

PHYSICAL = """
[render]
model = "physical"
width = 64
height = 48
max_depth = 5
background = [0.1, 0.2, 0.3]

[camera]
eye = [0, 1.2, 5]
look_at = [0, 0.5, 0]
up = [0, 1, 0]
fov = 45

[[lights]]
type = "point"
position = [2, 4, 3]
intensity = [30, 30, 30]

[[lights]]
type = "directional"
direction = [-1, -2, -0.5]
intensity = [0.5, 0.4, 0.3]

[materials.floor]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]
texture = { type = "checker", color_a = [0.8, 0.8, 0.8], color_b = [0.2, 0.3, 0.2], size = 0.37 }

[materials.red]
type = "diffuse"
reflectance = [0.8, 0.1, 0.1]

[materials.shiny]
type = "mirror"
specular_reflectance = [0.9, 0.9, 0.9]

[materials.glass]
type = "glass"
int_ior = 1.5
ext_ior = 1.0
""" + OBJECTS

# max_depth 0, one point light, diffuse only: what Mitsuba's `direct` integrator computes
DIRECT = """
[render]
model = "physical"
width = 64
height = 48
max_depth = 0

[camera]
eye = [0, 1.2, 5]
look_at = [0, 0.5, 0]
fov = 45

[[lights]]
type = "point"
position = [2, 4, 3]
intensity = [30, 25, 20]

[materials.floor]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]

[materials.red]
type = "diffuse"
reflectance = [0.8, 0.1, 0.1]

[materials.green]
type = "diffuse"
reflectance = [0.1, 0.7, 0.2]

[[objects]]
type = "polygon"
vertices = [[-8, 0, 8], [8, 0, 8], [8, 0, -8], [-8, 0, -8]]
material = "floor"

[[objects]]
type = "sphere"
center = [-1.0, 0.6, 0]
radius = 0.6
material = "red"

[[objects]]
type = "box"
min = [0.3, 0, -0.8]
max = [1.4, 1.1, 0.3]
material = "green"

[[objects]]
type = "cylinder"
base = [1.8, 0, 1.0]
apex = [1.8, 1.2, 1.0]
radius = 0.3
material = "red"
"""


def write_scene(folder: Path, name: str, text: str) -> Path:
    path = Path(folder) / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


# A Mitsuba scene as a Mitsuba user writes it: defaults, $substitution, refs,
# lookat, rotate/scale/translate/matrix, every shape of the subset.
USER_XML = """<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="res" value="48"/>
    <default name="red" value="0.8, 0.1, 0.1"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0, 1.6, 5.5" target="0, 0.4, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="$res"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <bsdf type="twosided" id="floor">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.45"/>
        </bsdf>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="$red"/>
    </bsdf>
    <bsdf type="conductor" id="mirror">
        <rgb name="specular_reflectance" value="0.9, 0.9, 0.8"/>
    </bsdf>
    <bsdf type="dielectric" id="glass">
        <float name="int_ior" value="1.5"/>
        <string name="ext_ior" value="vacuum"/>
    </bsdf>

    <emitter type="point">
        <point name="position" x="2" y="4" z="3"/>
        <rgb name="intensity" value="25"/>
    </emitter>
    <emitter type="directional">
        <vector name="direction" value="-0.4, -1, -0.6"/>
        <spectrum name="irradiance" value="0.6"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.05, 0.1, 0.2"/>
    </emitter>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="6"/>
        </transform>
        <ref id="floor"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-1.4" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <ref id="red"/>
    </shape>
    <shape type="sphere">
        <transform name="to_world">
            <scale value="0.45"/>
            <translate x="0" y="0.45" z="-0.6"/>
        </transform>
        <ref id="mirror"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.3" y="0.55" z="0.6"/>
        <float name="radius" value="0.5"/>
        <ref id="glass"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale x="0.35" y="0.5" z="0.35"/>
            <rotate y="1" angle="30"/>
            <translate x="-2.3" y="0.5" z="-1.6"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <matrix value="0.3 0 0 2.4  0 0.3 0 0.3  0 0 0.3 -0.8  0 0 0 1"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"/>
        </bsdf>
    </shape>
    <shape type="cylinder">
        <point name="p0" x="1.9" y="0" z="-1.6"/>
        <point name="p1" x="1.9" y="1.4" z="-1.6"/>
        <float name="radius" value="0.3"/>
        <ref id="mirror"/>
    </shape>
    <shape type="disk">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="0.5"/>
            <translate x="-0.4" y="0.01" z="1.5"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="tetra.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <translate x="0.7" y="0" z="-2.3"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="ply">
        <string name="filename" value="wedge.ply"/>
        <transform name="to_world">
            <translate x="-0.8" y="0" z="-2.5"/>
        </transform>
        <ref id="glass"/>
    </shape>
</scene>
"""

TETRA_OBJ = """# a tetrahedron
v 0 0 0
v 0.8 0 0
v 0.4 0 0.7
v 0.4 0.9 0.3
f 1 2 3
f 1 4 2
f 2 4 3
f 3 4 1
"""

WEDGE_PLY = """ply
format ascii 1.0
element vertex 6
property float x
property float y
property float z
element face 8
property list uchar int vertex_indices
end_header
0 0 0
0.8 0 0
0 0.8 0
0 0 0.6
0.8 0 0.6
0 0.8 0.6
3 0 2 1
3 3 4 5
3 0 1 4
3 0 4 3
3 1 2 5
3 1 5 4
3 2 0 3
3 2 3 5
"""


def write_user_xml(folder: Path) -> Path:
    folder = Path(folder)
    (folder / "tetra.obj").write_text(TETRA_OBJ, encoding="utf-8")
    (folder / "wedge.ply").write_text(WEDGE_PLY, encoding="utf-8")
    path = folder / "user.xml"
    path.write_text(USER_XML, encoding="utf-8")
    return path


def rgb_close(a, b, tol=1e-6) -> bool:
    return bool(np.all(np.abs(np.asarray(a) - np.asarray(b)) <= tol))

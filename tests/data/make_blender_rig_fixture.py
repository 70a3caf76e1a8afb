"""Make tests/data/blender-rig.glb and blender-rig.json with Blender (bpy): a camera on an
animated rig, for the import through animated parents (motionpath/io/gltf_world.py).

Run by hand (CI never needs Blender): `pip install bpy` in a separate Python 3.11 venv, then
`python tests/data/make_blender_rig_fixture.py`. Blender's own glTF exporter writes the .glb
(one binary file), and the .json holds what Blender evaluates for the camera's world transform
at every frame (location in metres, Blender's Z up; rotation quaternion [x, y, z, w]), so
tests/test_gltf_parents.py checks the composition against Blender's numbers.

The scene: an empty "Rig" that turns 150 degrees about Z and tilts 20 degrees about X while it
travels 3 m, Bezier-keyed at frames 1, 30 and 60 at 24 fps; a camera parented to it, 2 m out
along the rig's X and 1 m up, turning on its own (keys at 1, 45 and 60). Exported with "always
sample animations": the exporter writes every node's local transform per frame, one glTF
animation per object ("Rig", "Camera"), which `motionpath import --animation Rig,Camera` plays
together.
"""

import json
import math
from pathlib import Path

import bpy

HERE = Path(__file__).resolve().parent
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = 24
scene.frame_start, scene.frame_end = 1, 60

rig = bpy.data.objects.new("Rig", None)
scene.collection.objects.link(rig)
rig.rotation_mode = "XYZ"
for frame, loc, rot in [
    (1, (0.0, 0.0, 1.0), (0, 0, 0)),
    (30, (1.5, 0.5, 1.2), (10, 0, 80)),
    (60, (3.0, 0.0, 1.0), (20, 0, 150)),
]:
    rig.location = loc
    rig.rotation_euler = tuple(math.radians(a) for a in rot)
    rig.keyframe_insert("location", frame=frame)
    rig.keyframe_insert("rotation_euler", frame=frame)

cam_data = bpy.data.cameras.new("CameraData")
cam_data.sensor_fit = "VERTICAL"
cam = bpy.data.objects.new("Camera", cam_data)
scene.collection.objects.link(cam)
cam.parent = rig
cam.location = (2.0, 0.0, 1.0)
cam.rotation_mode = "XYZ"
for frame, rot in [(1, (80, 0, 90)), (45, (95, 5, 120)), (60, (90, 0, 100))]:
    cam.rotation_euler = tuple(math.radians(a) for a in rot)
    cam.keyframe_insert("rotation_euler", frame=frame)
scene.camera = cam

frames = []
for f in range(1, 61):
    scene.frame_set(f)
    m = cam.matrix_world
    q = m.to_quaternion()
    frames.append({"frame": f, "location": list(m.translation), "quat_xyzw": [q.x, q.y, q.z, q.w]})
(HERE / "blender-rig.json").write_text(
    json.dumps({"fps": 24, "blender": bpy.app.version_string, "frames": frames}, indent=1) + "\n"
)
bpy.ops.export_scene.gltf(
    filepath=str(HERE / "blender-rig.glb"),
    export_format="GLB",
    export_cameras=True,
    export_yup=True,
    export_animations=True,
    export_force_sampling=True,
    export_animation_mode="SCENE",
)
print("wrote", HERE / "blender-rig.glb", "and", HERE / "blender-rig.json")
